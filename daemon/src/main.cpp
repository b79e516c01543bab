// rheovaned: the experiment-control and data-acquisition daemon of the vane rheometer.
#include <CLI/CLI.hpp>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <csignal>
#include <fstream>
#include <sstream>
#include <cstdio>
#include <malloc.h>

#include <iostream>
#include <pthread.h>

#include "rheovane/daemon/access.hpp"
#include "rheovane/daemon/acq_config.hpp"
#include "rheovane/daemon/api.hpp"
#include "rheovane/daemon/calibration.hpp"
#include "rheovane/daemon/config.hpp"
#include "rheovane/daemon/deadman.hpp"
#include "rheovane/daemon/live_api.hpp"
#include "rheovane/daemon/queue_api.hpp"
#include "rheovane/daemon/rig_builder.hpp"
#include "rheovane/daemon/rpc_server.hpp"
#include "rheovane/daemon/run_recovery.hpp"
#include "rheovane/daemon/storage.hpp"
#include "rheovane/daemon/supervisor.hpp"
#include "rheovane/daemon/sweep_engine.hpp"
#include "rheovane/daemon/watchdog.hpp"
#include "rheovane/daemon/wire_rig.hpp"
#include "rheovane/sim/scene.hpp"
#include "check_command.hpp"
#include "tls_context.hpp"
#include "token_command.hpp"

namespace {

using namespace rheovane;

// Every thread inherits a mask with SIGINT/SIGTERM blocked; main waits for them synchronously,
// so shutdown runs in ordinary code, not in a signal handler.
sigset_t block_termination_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  return set;
}

void setup_logging(const daemon::DaemonConfig& config) {
  std::vector<spdlog::sink_ptr> sinks{std::make_shared<spdlog::sinks::stderr_color_sink_mt>()};
  if (!config.log_file.empty()) {
    sinks.push_back(std::make_shared<spdlog::sinks::basic_file_sink_mt>(config.log_file.string()));
  }
  auto logger = std::make_shared<spdlog::logger>("rheovaned", sinks.begin(), sinks.end());
  logger->set_level(spdlog::level::from_str(config.log_level));
  spdlog::set_default_logger(logger);
}

}  // namespace

namespace {

// One malloc arena per thread. glibc's default allows 8 per core, 16 on this 2-core VM, fewer than
// the daemon's ~30 threads, so some threads shared one. An I/O thread's allocation then waited on
// the arena's lock while a nice-10 request worker held it descheduled: under the flood,
// rig.status's p99 at the client was 49 ms with its handler's p99 at 28-48 ms; with an arena each,
// 5.5 ms and 0.2 ms (docs/performance/rpc.md). Arenas are made as threads first allocate, so this
// must run before any thread starts.
void give_each_thread_its_own_malloc_arena() {
  constexpr int arenas = 64;
  if (mallopt(M_ARENA_MAX, arenas) != 1) std::cerr << "rheovaned: mallopt(M_ARENA_MAX) refused; threads may share arenas\n";
}

}  // namespace

int main(int argc, char** argv) {
  give_each_thread_its_own_malloc_arena();
  CLI::App app{"rheovaned: experiment control and data acquisition for the vibrated-granular vane rheometer"};
  app.set_version_flag("--version", "rheovaned " RHEOVANE_VERSION);
  std::string config_path, scene_path, transport, address, log_level, runs_dir, token_file;
  int port = -1;
  app.add_option("--config", config_path, "TOML configuration file (see config/rheovaned.toml)")->check(CLI::ExistingFile);
  app.add_option("--emulate", scene_path, "run on the emulated rig described by this scene file (scenes/*.toml)")
      ->check(CLI::ExistingFile);
  app.add_option("--transport", transport,
                 "emulation transport: in-process, or wire (real drivers over OS transports); default: the scene's")
      ->check(CLI::IsMember({"in-process", "wire"}));
  app.add_option("--address", address, "listen address (default 127.0.0.1)");
  app.add_option("--port", port, "listen port (default 7410; 0 picks a free one)")->check(CLI::Range(0, 65535));
  app.add_option("--runs-dir", runs_dir, "directory for the run files (default runs/)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}));
  app.add_option("--token-file", token_file, "where to write the local operator token (default: keyed by port, "
                                            "under $XDG_RUNTIME_DIR/rheovane)");
  daemon::TokenCommand token_command;
  const auto* token = daemon::add_token_command(app, token_command);
  daemon::CheckCommand check_command;
  const auto* check = daemon::add_check_command(app, check_command);
  CLI11_PARSE(app, argc, argv);
  if (token->parsed()) return daemon::run_token_command(token_command, config_path);
  if (check->parsed()) return daemon::run_check_command(check_command, config_path, std::cout);

  const sigset_t signals = block_termination_signals();
  // A file-size limit (ulimit -f, systemd's LimitFSIZE) reached by a run file must fail that
  // write (EFBIG: the run ends failed, the rig is made safe), not kill the daemon with SIGXFSZ.
  std::signal(SIGXFSZ, SIG_IGN);
  try {
    daemon::DaemonConfig config;
    if (!config_path.empty()) config = daemon::load_config(config_path);
    if (!address.empty()) config.server.address = address;
    if (port >= 0) config.server.port = static_cast<std::uint16_t>(port);
    if (!runs_dir.empty()) config.runs_dir = runs_dir;
    if (!log_level.empty()) config.log_level = log_level;
    setup_logging(config);

    // A hardware rig: outputs off before anything else, then the dead-man guard (docs/SAFETY.md).
    std::unique_ptr<daemon::DeadmanGuard> deadman;
    if (scene_path.empty() && !config_path.empty()) deadman = daemon::secure_hardware_rig(config_path, config.runs_dir);
    std::unique_ptr<hal::Rig> rig;
    std::string rig_origin;
    std::optional<daemon::ShakerCalibrationSetup> calibration;  // wire emulation or the lab rig: the table and its file
    if (!scene_path.empty()) {
      const sim::Scene scene = sim::load_scene(scene_path);
      const auto how = transport.empty() ? daemon::scene_transport(scene) : daemon::parse_transport(transport);
#ifdef RHEOVANE_HAVE_WIRE_EMULATION
      if (how == daemon::EmulationTransport::wire) {
        const auto file = config.shaker_calibration_file.empty() ? config.runs_dir / "shaker-calibration.toml"
                                                                 : config.shaker_calibration_file;
        calibration = daemon::wire_calibration_setup(scene, file);
      }
#endif
      rig = daemon::build_emulated_rig(scene, how, calibration ? &calibration->driving : nullptr);
      rig_origin = scene_path;
      config.rig_material = scene.material.name;
      config.rig_material_origin = "scene " + scene_path;
    } else if (!config_path.empty() && (rig = daemon::build_hardware_rig(config_path))) {
      rig_origin = config_path + " [rig]";
      calibration = daemon::hardware_calibration_setup(config_path);
    } else {
      std::cerr << "rheovaned: no rig to drive. Describe the lab rig in the config's [rig] section "
                   "(docs/DRIVERS.md) and pass --config FILE, or run on the emulated rig with "
                   "--emulate scenes/surrogate-steel.toml\n";
      return 2;
    }
    spdlog::info("rig: {}", rig->description());
    if (calibration) calibration->laser_rate_hz = rig->displacement().nominal_rate_hz();
    if (calibration) {
      // Sweeps are refused outside the band the table covers (-32602 naming it), not at the point.
      config.limits.calibrated_min_hz = calibration->driving.min_hz();
      config.limits.calibrated_max_hz = calibration->driving.max_hz();
      config.limits.calibration_origin = calibration->origin;
      spdlog::info("shaker calibration: {} ({}-{} Hz); calibration.start writes {}", calibration->origin,
                   calibration->driving.min_hz(), calibration->driving.max_hz(), calibration->file.string());
    }

    daemon::RunStore store(config.runs_dir);
    (void)daemon::recover_interrupted_runs(store.directory(), daemon::deadman_report_path(store.directory()));
    jsonrpc::Dispatcher dispatcher("rheovane", RHEOVANE_VERSION, config.rpc);
    std::unique_ptr<daemon::RpcServer> server;
    // Live results go to the sessions that asked (live.subscribe), each at its own rate. Declared
    // before the engine, so the engine's publisher thread is gone before the hub is.
    daemon::LiveHub live([&server](const std::string& peer, const jsonrpc::json& n) { return server && server->send_to(peer, n); });
    const daemon::acq::LoopOptions acquisition =
        config_path.empty() ? daemon::acq::LoopOptions{} : daemon::load_acquisition_options(config_path);
    daemon::SweepEngine engine(
        *rig, store, rig_origin,
        [&server](const std::string& method, const jsonrpc::json& params) {
          if (server) server->broadcast(jsonrpc::make_notification(method, params));
        },
        acquisition);
    if (!scene_path.empty()) {
      std::ifstream scene_file(scene_path);
      std::ostringstream text;
      text << scene_file.rdbuf();
      engine.set_scene_text(text.str());
    }
    auto broadcast = [&server](const std::string& method, const jsonrpc::json& params) {
      if (server) server->broadcast(jsonrpc::make_notification(method, params));
    };
    daemon::Supervisor supervisor(*rig, engine, broadcast, daemon::supervisor_options(config),
                                  [&engine] { return engine.acquisition().monitor(); });
    supervisor.start();
    daemon::Calibrator calibrator(calibration, engine, supervisor, broadcast);
    daemon::register_api(dispatcher, {engine, store, config, supervisor, calibration ? &calibrator : nullptr});
    engine.acquisition().set_publisher([&live](daemon::acq::LiveFrame&& f) { live.deliver(std::move(f)); });
    daemon::register_live_api(dispatcher, live, engine);
    daemon::QueueRunner queue({supervisor, engine, store, config, broadcast, calibration ? &calibrator : nullptr},
                              daemon::load_queue_options(config_path));
    daemon::register_queue_api(dispatcher, queue);
    daemon::AccessControl access(dispatcher, config, token_file, config_path);

    server = std::make_unique<daemon::RpcServer>(dispatcher, config.server);
    server->start();
    access.announce(server->port(), rig->description());
    // One line on stdout that scripts can wait for (the bound port matters with --port 0).
    const bool tls = config.server.tls();
    std::printf("rheovaned listening on %s://%s:%u (POST /rpc, WebSocket /ws%s)\n", tls ? "https" : "http",
                config.server.address.c_str(), static_cast<unsigned>(server->port()), tls ? ", TLS only" : "");
    std::fflush(stdout);
    const auto server_answers = [&, tls] {
      const auto probe = tls ? daemon::tls_server_answers : daemon::http_server_answers;
      return probe(config.server.address, server->port(), std::chrono::seconds(2));
    };
    daemon::SystemdWatchdog watchdog({{"sweep engine", [&engine] { return !engine.status().is_null(); }},
                                      {"rpc server", server_answers}});
    watchdog.ready("serving on port " + std::to_string(server->port()));

    int received = 0;
    sigwait(&signals, &received);
    spdlog::info("signal {}: shutting down", received == SIGINT ? "SIGINT" : "SIGTERM");
    watchdog.stop();
    queue.shutdown();  // before the sweep is aborted: the plan it ran is kept as interrupted, not aborted
    supervisor.shutdown(received == SIGINT ? "SIGINT" : "SIGTERM");
    engine.acquisition().set_publisher({});  // no frame may reach the hub or the server below
    server->stop();
    const hal::Outcome off = rig->safe_off_all();
    if (!off.ok()) spdlog::error("safe-off incomplete: {}", off.message);
    if (deadman && off.ok()) deadman->release();  // otherwise the guard tries too, as the daemon exits
    spdlog::info("stopped; rig safe");
    return 0;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    std::cerr << "rheovaned: " << e.what() << "\n";
    return 1;
  }
}
