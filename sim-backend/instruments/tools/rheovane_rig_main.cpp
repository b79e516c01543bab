// rheovane-rig SCENE: runs the virtual rig alone, its instruments on real OS transports, and
// prints their endpoints as one JSON line on stdout, so rheovaned (or any SCPI/serial/CAN
// tool) can connect. Runs until SIGINT/SIGTERM, or for --duration seconds.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <string>
#include <thread>

#include "rheovane/sim/instruments/virtual_instrument_set.hpp"
#include "rheovane/sim/rig_factory.hpp"

namespace {
std::atomic<bool> stop_requested{false};
void on_signal(int) { stop_requested = true; }

int usage() {
  std::cerr << "usage: rheovane-rig SCENE.toml [--duration SECONDS]\n"
               "Serves the scene's virtual instruments; prints {\"endpoints\":{...}} as one JSON line.\n";
  return 2;
}
}  // namespace

int main(int argc, char** argv) {
  std::string scene_path;
  double duration = 0.0;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--duration" && i + 1 < argc) {
      duration = std::atof(argv[++i]);
    } else if (a == "-h" || a == "--help") {
      return usage();
    } else if (scene_path.empty()) {
      scene_path = a;
    } else {
      return usage();
    }
  }
  if (scene_path.empty()) return usage();
  try {
    auto scene = rheovane::sim::load_scene(scene_path);
    rheovane::sim::instruments::VirtualInstrumentSet set(scene, rheovane::sim::make_virtual_rig(scene));
    set.start();
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    std::cout << set.endpoints_json() << std::endl;
    auto start = std::chrono::steady_clock::now();
    while (!stop_requested) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (duration > 0 && std::chrono::steady_clock::now() - start > std::chrono::duration<double>(duration)) break;
    }
    set.stop();
  } catch (const std::exception& e) {
    std::cerr << "rheovane-rig: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
