// Timings of deformation transfer on ICT (6,706 vertices, 13,120 triangles):
// Create (build + factor for one target) and Transfer (one expression).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <iostream>

#include "core/eval/deformation_transfer.h"
#include "core/mesh/mesh_io.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

Mesh Load(const std::string& name) {
  auto mesh = ReadMesh(testing::IctDataDir() + "/" + name);
  if (!mesh.ok()) {
    std::cerr << mesh.status() << "\n";
    std::abort();
  }
  return *std::move(mesh);
}

void BM_Create(benchmark::State& state) {
  const Mesh target = Load("identity/identity000.obj");
  for (auto _ : state) {
    auto dt = DeformationTransfer::Create(target);
    if (!dt.ok()) state.SkipWithError("Create failed");
    benchmark::DoNotOptimize(dt);
  }
}
BENCHMARK(BM_Create)->Unit(benchmark::kMillisecond);

void BM_Transfer(benchmark::State& state) {
  const Mesh target = Load("identity/identity000.obj");
  const Mesh source = Load("neutral.obj");
  const Mesh jaw = Load("expression/jawOpen.obj");
  auto dt = DeformationTransfer::Create(target);
  if (!dt.ok()) {
    state.SkipWithError("Create failed");
    return;
  }
  for (auto _ : state) {
    auto result = dt->Transfer(source.positions, jaw.positions);
    benchmark::DoNotOptimize(result);
  }
}
BENCHMARK(BM_Transfer)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace facetune

BENCHMARK_MAIN();
