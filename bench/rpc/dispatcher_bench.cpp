// The JSON-RPC core alone (parse, validate, dispatch, serialise), without any transport: the
// floor under rpc_load's per-request latency.
#include <benchmark/benchmark.h>

#include <string>

#include "rheovane/protocols/jsonrpc.hpp"

namespace {

using rheovane::jsonrpc::CallContext;
using rheovane::jsonrpc::Dispatcher;
using rheovane::jsonrpc::json;

Dispatcher make_dispatcher() {
  Dispatcher d("bench", "1");
  d.add("echo", [](const json& p, const CallContext&) { return p; });
  d.add("shake", [](const json& p, const CallContext&) {
    return json{{"amplitude_mm", rheovane::jsonrpc::require_number(p, "amplitude_mm", 0.001, 0.2)}};
  });
  return d;
}

void BM_HandleEcho(benchmark::State& state) {
  const auto d = make_dispatcher();
  const std::string request = R"({"jsonrpc":"2.0","method":"echo","params":{"amplitude_mm":0.1,"frequency_hz":50},"id":1})";
  for (auto _ : state) benchmark::DoNotOptimize(d.handle(request));
}
BENCHMARK(BM_HandleEcho);

void BM_HandleInvalidParams(benchmark::State& state) {
  const auto d = make_dispatcher();
  const std::string request = R"({"jsonrpc":"2.0","method":"shake","params":{"amplitude_mm":5},"id":1})";
  for (auto _ : state) benchmark::DoNotOptimize(d.handle(request));
}
BENCHMARK(BM_HandleInvalidParams);

void BM_HandleBatch(benchmark::State& state) {
  const auto d = make_dispatcher();
  json batch = json::array();
  for (int i = 0; i < state.range(0); ++i) batch.push_back(rheovane::jsonrpc::make_request("echo", json{{"i", i}}, i));
  const auto request = batch.dump();
  for (auto _ : state) benchmark::DoNotOptimize(d.handle(request));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_HandleBatch)->Arg(10)->Arg(100);

void BM_Discover(benchmark::State& state) {
  const auto d = make_dispatcher();
  const std::string request = R"({"jsonrpc":"2.0","method":"rpc.discover","id":1})";
  for (auto _ : state) benchmark::DoNotOptimize(d.handle(request));
}
BENCHMARK(BM_Discover);

}  // namespace

BENCHMARK_MAIN();
