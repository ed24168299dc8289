// FaceTuneGAN network benchmarks on the ICT hierarchy (6,706 vertices) and its
// subdivision (26,534): the spiral gather against PyTorch's index_select +
// index_add (the peer's way), and Transfer (content + style + decode),
// Encode (content + style) and Decode at batch 1 and 8 under InferenceMode
// (default architecture, latents 4 + 4 as the peer's).
//
//   build/release/bench/nn_bench --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
//
// Threads: FACETUNE_THREADS (default 1 for the op benchmarks' per-core view);
// glibc's mmap threshold is raised first, as the trainer and server do.
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <torch/torch.h>

#include <cstdlib>

#include "core/nn/csr_op.h"
#include "core/nn/facetune_gan.h"
#include "core/topology/hierarchy.h"
#include "core/topology/spiral.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

const NetTopology& Topology(int64_t size) {
  static std::shared_ptr<const NetTopology> topo[2];
  if (!topo[size]) {
    const Mesh& m =
        size == 0 ? testing::IctNeutral() : testing::IctSubdivided();
    auto h = BuildHierarchy(m);
    auto sp = ComputeHierarchySpirals(*h);
    topo[size] = *MakeNetTopology(*h, *sp);
  }
  return *topo[size];
}

// Args: mesh (0 ICT, 1 subdivided), implementation (0 ours, 1 index_add).
void BM_SpiralGatherTrain(benchmark::State& state) {
  const NetTopology& t = Topology(state.range(0));
  const CsrOperator& op = *t.spirals[0];
  torch::Tensor x = torch::randn({8, t.sizes[0], 32}, torch::requires_grad());
  torch::Tensor g = torch::randn({8, op.out, 32});
  for (auto _ : state) {
    torch::Tensor y =
        state.range(1) == 0 ? CsrApply(x, op) : CsrApplyReference(x, op);
    y.backward(g);
    benchmark::DoNotOptimize(x.grad().data_ptr());
    x.mutable_grad().reset();
  }
  state.SetLabel(state.range(1) == 0 ? "csr (ours)" : "index_add (peer)");
}
BENCHMARK(BM_SpiralGatherTrain)
    ->Args({0, 0})
    ->Args({0, 1})
    ->Args({1, 0})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond);

// Args: mesh, batch.
void BM_Transfer(benchmark::State& state) {
  const NetTopology& t = Topology(state.range(0));
  torch::manual_seed(0);
  auto topo = std::make_shared<NetTopology>(t);
  Generator g(topo, GeneratorOptions{});
  g->eval();
  const int64_t b = state.range(1);
  torch::Tensor x = torch::randn({b, t.sizes[0], 3});
  torch::Tensor s = torch::randn({b, t.sizes[0], 3});
  torch::InferenceMode guard;
  for (auto _ : state) {
    torch::Tensor y = g->decode(g->content(x), g->style(s));
    benchmark::DoNotOptimize(y.data_ptr());
  }
  state.counters["faces"] = static_cast<double>(b);
}
BENCHMARK(BM_Transfer)
    ->Args({0, 1})
    ->Args({0, 8})
    ->Args({1, 1})
    ->Args({1, 8})
    ->Unit(benchmark::kMillisecond);

// Encode (content + style codes of B faces) and Decode (B faces from codes)
// alone. Args: mesh, batch.
void BM_Encode(benchmark::State& state) {
  const NetTopology& t = Topology(state.range(0));
  torch::manual_seed(0);
  Generator g(std::make_shared<NetTopology>(t), GeneratorOptions{});
  g->eval();
  torch::Tensor x = torch::randn({state.range(1), t.sizes[0], 3});
  torch::InferenceMode guard;
  for (auto _ : state) {
    torch::Tensor c = g->content(x), s = g->style(x);
    benchmark::DoNotOptimize(c.data_ptr());
    benchmark::DoNotOptimize(s.data_ptr());
  }
}
BENCHMARK(BM_Encode)
    ->Args({0, 1})
    ->Args({0, 8})
    ->Args({1, 1})
    ->Args({1, 8})
    ->Unit(benchmark::kMillisecond);

void BM_Decode(benchmark::State& state) {
  const NetTopology& t = Topology(state.range(0));
  torch::manual_seed(0);
  Generator g(std::make_shared<NetTopology>(t), GeneratorOptions{});
  g->eval();
  const GeneratorOptions& o = g->options();
  torch::Tensor c = torch::randn({state.range(1), o.content_dim});
  torch::Tensor s = torch::randn({state.range(1), o.style_dim});
  torch::InferenceMode guard;
  for (auto _ : state) {
    torch::Tensor y = g->decode(c, s);
    benchmark::DoNotOptimize(y.data_ptr());
  }
}
BENCHMARK(BM_Decode)
    ->Args({0, 1})
    ->Args({0, 8})
    ->Args({1, 1})
    ->Args({1, 8})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace facetune

int main(int argc, char** argv) {
  // Keep large tensors in the heap instead of fresh mmaps (page faults made
  // gather + linear 5-6x slower here).
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  const char* env = std::getenv("FACETUNE_THREADS");
  at::set_num_threads(env ? std::atoi(env) : 1);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
