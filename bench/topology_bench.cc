// core/topology benchmarks on the ICT template (6,706 vertices) and its
// midpoint subdivision (26,534 vertices, FaceScape size).
//
//   build/topo/tests/core/topology/topology_bench
//       [--benchmark_repetitions=3 --benchmark_report_aggregates_only=true]
//
// Counters on BM_BuildHierarchy: l1..l4 (vertex count per level),
// mean_mm_l* / max_mm_l* (distance from each finer vertex to its up-sampled
// position on that level's mesh).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <string>
#include <vector>

#include "core/topology/hierarchy.h"
#include "core/topology/laplacian.h"
#include "core/topology/serialize.h"
#include "core/topology/spiral.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

const Mesh& Input(int64_t size) {
  return size == 0 ? testing::IctNeutral() : testing::IctSubdivided();
}

void BM_BuildHierarchy(benchmark::State& state) {
  const Mesh& mesh = Input(state.range(0));
  MeshHierarchy h;
  for (auto _ : state) {
    auto built = BuildHierarchy(mesh);
    if (!built.ok()) {
      state.SkipWithError(std::string(built.status().message()).c_str());
      return;
    }
    h = *std::move(built);
    benchmark::DoNotOptimize(h);
  }
  for (size_t l = 0; l < h.levels.size(); ++l) {
    const std::string n = std::to_string(l + 1);
    const Mesh& fine = h.MeshAt(l);
    const Positions up =
        ApplySparseOp(h.levels[l].up, h.levels[l].mesh.positions);
    double mean = 0, max = 0;
    for (int64_t i = 0; i < fine.num_vertices(); ++i) {
      const double e =
          (up.row(i) - fine.positions.row(i)).cast<double>().norm();
      mean += e;
      max = std::max(max, e);
    }
    state.counters["l" + n] =
        static_cast<double>(h.levels[l].mesh.num_vertices());
    state.counters["mean_mm_l" + n] =
        mean / static_cast<double>(fine.num_vertices());
    state.counters["max_mm_l" + n] = max;
  }
  state.SetLabel(std::to_string(mesh.num_vertices()) + " vertices");
}
BENCHMARK(BM_BuildHierarchy)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_ComputeSpirals(benchmark::State& state) {
  const Mesh& mesh = Input(state.range(0));
  for (auto _ : state) {
    auto s = ComputeSpirals(mesh);
    benchmark::DoNotOptimize(s);
  }
  state.SetLabel(std::to_string(mesh.num_vertices()) + " vertices");
}
BENCHMARK(BM_ComputeSpirals)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_SerializeHierarchy(benchmark::State& state) {
  const auto h = BuildHierarchy(testing::IctNeutral());
  std::string bytes;
  for (auto _ : state) {
    bytes = SerializeHierarchy(*h);
    auto back = DeserializeHierarchy(bytes);
    benchmark::DoNotOptimize(back);
  }
  state.counters["bytes"] = static_cast<double>(bytes.size());
}
BENCHMARK(BM_SerializeHierarchy)->Unit(benchmark::kMillisecond);

// Laplacian loss of a batch of 16 ICT faces.
void BM_LaplacianLoss(benchmark::State& state) {
  const Mesh& mesh = testing::IctNeutral();
  const auto lap = UniformLaplacian::Create(mesh);
  const std::vector<Positions> batch(16, mesh.positions);
  for (auto _ : state) {
    auto loss = lap->Loss(batch);
    benchmark::DoNotOptimize(loss);
  }
}
BENCHMARK(BM_LaplacianLoss)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace facetune

BENCHMARK_MAIN();
