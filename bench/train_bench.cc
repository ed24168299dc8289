// Training throughput: one FaceTuneGAN step (D update with R1 + G update with
// every loss) with the peer's network (BM_TrainStep/0/8), batch 8, ICT topology
// (6,706 vertices), in samples/s, to compare with the PyTorch peer
// (../shared/peer/ftgan_ref.py) run in the same session.
//
//   FACETUNE_THREADS=2 build/release/bench/train_bench
//   --benchmark_repetitions=3
#include <ATen/Parallel.h>
#include <benchmark/benchmark.h>
#include <malloc.h>

#include <cstdlib>

#include "core/data/ict_synth.h"
#include "core/topology/hierarchy.h"
#include "core/topology/spiral.h"
#include "tests/testing/test_data.h"
#include "trainer/presets.h"
#include "trainer/training.h"
#include "trainer/training_data.h"

namespace facetune::trainer {
namespace {

// Args: network (0: the PyTorch peer's, i.e. the "paper" preset with
// channels 32, 32, 32, 64 for G and D, no linear path, latents 20 + 5;
// 1: the "default" preset as it stands), batch.
void BM_TrainStep(benchmark::State& state) {
  static const Dataset* ds = [] {
    auto model = LoadIctModel(testing::IctDataDir());
    SynthOptions o;
    o.subjects = 4;
    auto synth = IctSynth::Create(*std::move(model), o);
    return new Dataset(
        *GenerateIctCoupled(*synth, testing::TempDir() + "/bench"));
  }();
  auto opt = *PresetOptions(state.range(0) == 0 ? "paper" : "default");
  if (state.range(0) == 0) {
    // Pinned, whatever the preset becomes: the peer's widths.
    opt.generator.channels = {32, 32, 32, 64};
    opt.discriminator.channels = {32, 32, 32, 64};
    opt.generator.linear_path = false;
  }
  opt.batch = state.range(1);
  opt.steps = 1 << 30;
  auto hierarchy = BuildHierarchy(ds->topology);
  auto spirals = ComputeHierarchySpirals(*hierarchy);
  auto topo = *MakeNetTopology(*hierarchy, *spirals);
  auto trainer =
      *Trainer::Create(*MakeTrainingData(*ds, {0, 1, 2, 3}, topo), opt);
  trainer->Step();  // warm-up
  for (auto _ : state) trainer->Step();
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * opt.batch),
                         benchmark::Counter::kIsRate);
  state.SetLabel(state.range(0) == 0 ? "peer's network (32,32,32,64)"
                                     : "default preset");
}
BENCHMARK(BM_TrainStep)
    ->Args({0, 8})
    ->Args({1, 8})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(5);

}  // namespace
}  // namespace facetune::trainer

int main(int argc, char** argv) {
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  const char* env = std::getenv("FACETUNE_THREADS");
  at::set_num_threads(env ? std::atoi(env) : 2);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
