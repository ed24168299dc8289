// Draco wire codec and mesh file benchmarks on the ICT template (6,706
// vertices) and its midpoint subdivision (26,5k vertices, FaceScape size).
//
//   build/release/bench/mesh_codec_bench --benchmark_repetitions=5 \\ (one
//   line)
//       --benchmark_report_aggregates_only=true
//
// Counters: bytes (encoded size), ratio (raw float32 positions + int32 faces
// over encoded size), max_err_mm (largest vertex displacement).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <random>
#include <string>

#include "core/mesh/draco_codec.h"
#include "core/mesh/mesh_io.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

const Mesh& Input(int64_t size) {
  return size == 0 ? testing::IctNeutral() : testing::IctSubdivided();
}

DracoEncodeOptions Options(int64_t method, int64_t bits, int64_t speed,
                           int64_t entropy) {
  DracoEncodeOptions o;
  o.entropy_coding = entropy != 0;
  o.method = static_cast<DracoMethod>(method);
  o.position_bits = static_cast<int>(bits);
  o.speed = static_cast<int>(speed);
  return o;
}

void SetLabel(benchmark::State& state, const Mesh& mesh,
              const DracoEncodeOptions& opt, const std::string& bytes) {
  static const char* kMethods[] = {"edgebreaker", "sequential", "positions"};
  auto back = DecodeDraco(bytes);
  const double raw = mesh.num_vertices() * 12.0 + mesh.num_faces() * 12.0;
  state.counters["bytes"] = static_cast<double>(bytes.size());
  state.counters["ratio"] = raw / static_cast<double>(bytes.size());
  state.counters["max_err_mm"] =
      back.ok() ? MaxVertexDistance(mesh.positions, back->positions) : -1;
  state.SetLabel(std::string(kMethods[static_cast<int>(opt.method)]) +
                 (opt.entropy_coding ? "" : " fixed-width") +
                 " V=" + std::to_string(mesh.num_vertices()));
}

// Args: mesh (0 ICT, 1 subdivided), method, bits, speed, entropy coding.
void BM_DracoEncode(benchmark::State& state) {
  const Mesh& mesh = Input(state.range(0));
  const auto opt =
      Options(state.range(1), state.range(2), state.range(3), state.range(4));
  std::string bytes;
  for (auto _ : state) {
    bytes = *EncodeDraco(mesh, opt);
    benchmark::DoNotOptimize(bytes.data());
  }
  SetLabel(state, mesh, opt, bytes);
}

void BM_DracoDecode(benchmark::State& state) {
  const Mesh& mesh = Input(state.range(0));
  const auto opt =
      Options(state.range(1), state.range(2), state.range(3), state.range(4));
  const std::string bytes = *EncodeDraco(mesh, opt);
  for (auto _ : state) {
    auto m = DecodeDraco(bytes);
    benchmark::DoNotOptimize(m);
  }
  SetLabel(state, mesh, opt, bytes);
}

void BM_DracoRoundTrip(benchmark::State& state) {
  const Mesh& mesh = Input(state.range(0));
  const auto opt =
      Options(state.range(1), state.range(2), state.range(3), state.range(4));
  std::string bytes;
  for (auto _ : state) {
    bytes = *EncodeDraco(mesh, opt);
    auto m = DecodeDraco(bytes);
    benchmark::DoNotOptimize(m);
  }
  SetLabel(state, mesh, opt, bytes);
}

void CodecArgs(benchmark::internal::Benchmark* b) {
  for (int mesh : {0, 1}) {
    for (int method : {0, 1, 2}) {
      for (int bits : {14, 15, 16}) b->Args({mesh, method, bits, 7, 1});
    }
    b->Args({mesh, 0, 16, 0, 1});   // edgebreaker, slowest / smallest
    b->Args({mesh, 0, 16, 10, 1});  // edgebreaker, fastest
    b->Args({mesh, 2, 15, 7, 0});   // the wire form, fixed-width
    b->Args({mesh, 2, 0, 7, 1});    // the wire form, raw float32
  }
  b->Unit(benchmark::kMicrosecond);
}

BENCHMARK(BM_DracoEncode)->Apply(CodecArgs);
BENCHMARK(BM_DracoDecode)->Apply(CodecArgs);
BENCHMARK(BM_DracoRoundTrip)->Apply(CodecArgs);

// Rejection time of hostile buffers: truncations, bit flips with and without
// the checksum. Reports the slowest single rejection as max_ms.
void BM_HostileReject(benchmark::State& state) {
  const std::string full = *EncodeDraco(testing::IctNeutral());
  const std::string payload = full.substr(0, full.size() - 16);
  std::vector<std::string> hostile;
  std::mt19937 rng(5);
  for (int i = 0; i < 64; ++i) {
    hostile.push_back(payload.substr(0, rng() % payload.size()));
    std::string flipped = payload;
    flipped[rng() % flipped.size()] ^= static_cast<char>(1 << (rng() % 8));
    hostile.push_back(flipped);
    std::string sealed = full;
    sealed[rng() % payload.size()] ^= 1;
    hostile.push_back(sealed);
  }
  double max_ms = 0;
  for (auto _ : state) {
    for (const std::string& h : hostile) {
      const auto t0 = std::chrono::steady_clock::now();
      auto m = DecodeDraco(h);
      benchmark::DoNotOptimize(m);
      max_ms = std::max(max_ms, std::chrono::duration<double, std::milli>(
                                    std::chrono::steady_clock::now() - t0)
                                    .count());
    }
  }
  state.counters["max_ms"] = max_ms;
  state.counters["buffers"] = static_cast<double>(hostile.size());
}
BENCHMARK(BM_HostileReject)->Unit(benchmark::kMillisecond);

// File reads. Arg: 0 OBJ (ICT's own file), 1 binary PLY, 2 ASCII PLY.
void BM_ReadFile(benchmark::State& state) {
  std::string path;
  if (state.range(0) == 0) {
    path = testing::IctDataDir() + "/neutral.obj";
  } else {
    WriteMeshOptions opt;
    opt.binary = state.range(0) == 1;
    path = testing::TempDir() + (opt.binary ? "/bench-b.ply" : "/bench-a.ply");
    if (!WriteMesh(path, testing::IctNeutral(), opt).ok()) std::abort();
  }
  for (auto _ : state) {
    auto m = ReadMesh(path);
    benchmark::DoNotOptimize(m);
  }
  state.SetLabel(state.range(0) == 0   ? "obj"
                 : state.range(0) == 1 ? "ply-binary"
                                       : "ply-ascii");
}
BENCHMARK(BM_ReadFile)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace facetune

BENCHMARK_MAIN();
