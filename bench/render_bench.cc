// Timings of the software renderer and PNG encoder on the ICT template
// (6,706 vertices, 13,120 triangles).
#include <benchmark/benchmark.h>

#include "core/render/colormap.h"
#include "core/render/png.h"
#include "core/render/rasterizer.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

void BM_RenderIct(benchmark::State& state) {
  const Mesh& mesh = testing::IctNeutral();
  RenderOptions options;
  options.width = options.height = static_cast<int>(state.range(0));
  for (auto _ : state) {
    Image image = RenderMesh(mesh, nullptr, options);
    benchmark::DoNotOptimize(image.rgb.data());
  }
}
BENCHMARK(BM_RenderIct)
    ->Arg(256)
    ->Arg(512)
    ->Arg(1024)
    ->Unit(benchmark::kMillisecond);

void BM_RenderIctErrorColors(benchmark::State& state) {
  const Mesh& mesh = testing::IctNeutral();
  std::vector<float> error(mesh.num_vertices());
  for (int64_t v = 0; v < mesh.num_vertices(); ++v) {
    error[v] = static_cast<float>(v % 100) / 10;
  }
  for (auto _ : state) {
    const std::vector<Eigen::Vector3f> colors = ErrorColors(error, 5);
    Image image = RenderMesh(mesh, &colors, RenderOptions{});
    benchmark::DoNotOptimize(image.rgb.data());
  }
}
BENCHMARK(BM_RenderIctErrorColors)->Unit(benchmark::kMillisecond);

void BM_EncodePng512(benchmark::State& state) {
  const Image image = RenderMesh(testing::IctNeutral(), nullptr, {});
  for (auto _ : state) {
    auto png = EncodePng(image);
    benchmark::DoNotOptimize(png);
  }
}
BENCHMARK(BM_EncodePng512)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace facetune

BENCHMARK_MAIN();
