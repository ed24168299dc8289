// FaceModel benchmarks on the ICT template (6,706 vertices) with the test
// bundle of test_model.h (default architecture, untrained weights: the cost
// does not depend on the values):
//   BM_Transfer/B        FaceModel::Transfer of B faces, style from a mesh
//                        (content of B + style of 1 + decode of B, with
//                        input checks, normalization and copies)
//   BM_TransferClass/B   the same with a class's style (no style encoder)
//   BM_BundleTransfer/B/R  FaceModel::Transfer of B copies of the template
//                        with the style of a class, on the bundle named by
//                        $FACETUNE_BENCH_BUNDLE (e.g. the default preset's;
//                        the benchmark reports an error without it); R = 1
//                        as trained (residual translation when the bundle
//                        has it), R = 0 the same weights decoding plainly
//   BM_BundleTransferMode/mode:M  FaceModel::Transfer of one template face
//                        on $FACETUNE_BENCH_BUNDLE as trained, the style
//                        by class name (M = 0), from a face's mesh (1) or as
//                        the change from that face's neutral (2)
//   BM_BundleGenerateRig  FaceModel::GenerateRig of the template, every
//                        class, on $FACETUNE_BENCH_BUNDLE (the rig a
//                        platform asks for once per avatar; counter
//                        "shapes")
//   BM_BundleTransferOnWorker/I  BM_BundleTransfer/1/1 (on the test bundle
//                        without $FACETUNE_BENCH_BUNDLE) run on one persistent
//                        std::thread, as the server's worker pool runs it
//                        (manual time, measured on that thread); I = 1 the
//                        thread first calls at::set_num_threads (OpenMP's
//                        thread count is a per-thread setting)
//   BM_GeneratorOnly/B   the network alone on prepared tensors, for the
//                        FaceModel overhead
//   BM_BundleWrite / BM_BundleRead   WriteBundle / ReadBundle of the bundle
//   BM_BenchBundleRead/0|1  ReadBundle of $FACETUNE_BENCH_BUNDLE written
//                        uncompressed / compressed (format version 3)
//                        (counters: "bytes" the file size; hierarchy,
//                        spirals, weights: the sizes of those fields)
//   BM_Create            FaceModel::Create from parsed contents
//
//   build/model/bench/model_bench --benchmark_repetitions=3
//     --benchmark_report_aggregates_only=true        (one command line)
//
// One intra-op thread (at::set_num_threads(1)) and glibc's mmap and trim
// thresholds raised to 1 GiB, as facetune-server does.
#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <benchmark/benchmark.h>
#include <c10/core/InferenceMode.h>
#include <malloc.h>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "core/model/bundle.h"
#include "core/model/face_model.h"
#include "core/util/file.h"
#include "tests/core/model/test_generator.h"
#include "tests/core/model/test_model.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

const FaceModel& Model() {
  static const std::shared_ptr<const FaceModel>* model = [] {
    auto m = FaceModel::Create(testing::IctTestModel().contents);
    if (!m.ok()) {
      std::fprintf(stderr, "%s\n", std::string(m.status().message()).c_str());
      std::abort();
    }
    return new std::shared_ptr<const FaceModel>(*m);
  }();
  return **model;
}

std::vector<Positions> Faces(int64_t n) {
  const auto& faces = testing::IctTestModel().faces;
  std::vector<Positions> out;
  for (int64_t i = 0; i < n; ++i) out.push_back(faces[i % faces.size()]);
  return out;
}

void BM_Transfer(benchmark::State& state) {
  const FaceModel& m = Model();
  const std::vector<Positions> in = Faces(state.range(0));
  const TransferRequest request{
      in, StyleFromMesh{testing::IctTestModel().faces[5]}};
  for (auto _ : state) {
    auto out = m.Transfer(request);
    if (!out.ok()) state.SkipWithError("Transfer failed");
    benchmark::DoNotOptimize(out->faces.data());
  }
  state.counters["faces"] = static_cast<double>(state.range(0));
}
BENCHMARK(BM_Transfer)->Arg(1)->Arg(8)->Unit(benchmark::kMillisecond);

void BM_TransferClass(benchmark::State& state) {
  const FaceModel& m = Model();
  const std::vector<Positions> in = Faces(state.range(0));
  const TransferRequest request{in, StyleFromClass{"smile"}};
  for (auto _ : state) {
    auto out = m.Transfer(request);
    if (!out.ok()) state.SkipWithError("Transfer failed");
    benchmark::DoNotOptimize(out->faces.data());
  }
}
BENCHMARK(BM_TransferClass)->Arg(1)->Arg(8)->Unit(benchmark::kMillisecond);

// The bundle of $FACETUNE_BENCH_BUNDLE, as trained (residual = its own
// setting) and with residual translation off, or why there is none.
struct BenchModels {
  std::shared_ptr<const FaceModel> trained, plain;
  std::string error;
};
const BenchModels& BenchBundle() {
  static const BenchModels* models = [] {
    auto* m = new BenchModels;
    const char* path = std::getenv("FACETUNE_BENCH_BUNDLE");
    if (path == nullptr) {
      m->error = "set FACETUNE_BENCH_BUNDLE to a model bundle (.ftb)";
      return m;
    }
    auto contents = ReadBundle(path);
    if (!contents.ok()) {
      m->error = std::string(contents.status().message());
      return m;
    }
    auto trained = FaceModel::Create(*contents);
    contents->architecture.residual = false;
    auto plain = FaceModel::Create(*contents);
    if (!trained.ok() || !plain.ok()) {
      m->error =
          std::string((trained.ok() ? plain : trained).status().message());
      return m;
    }
    m->trained = *trained;
    m->plain = *plain;
    return m;
  }();
  return *models;
}

void BM_BundleTransfer(benchmark::State& state) {
  const BenchModels& models = BenchBundle();
  const FaceModel* m =
      (state.range(1) != 0 ? models.trained : models.plain).get();
  if (m == nullptr) {
    state.SkipWithError(models.error.c_str());
    return;
  }
  const std::vector<Positions> in(static_cast<size_t>(state.range(0)),
                                  m->template_mesh().positions);
  const TransferRequest request{in, StyleFromClass{m->expressions().back()}};
  for (auto _ : state) {
    auto out = m->Transfer(request);
    if (!out.ok()) state.SkipWithError("Transfer failed");
    benchmark::DoNotOptimize(out->faces.data());
  }
  state.counters["residual"] = m->residual() ? 1 : 0;
}
BENCHMARK(BM_BundleTransfer)
    ->ArgsProduct({{1, 8}, {1, 0}})
    ->Unit(benchmark::kMillisecond);

// The three ways a caller names the target expression (docs/benchmarks.md
// "Per request type"): 0 by class name, 1 from a face's mesh, 2 as a change
// (a face and that person's neutral, support at its default).
TransferRequest ModeRequest(const FaceModel& m, int64_t mode) {
  const Positions& base = m.template_mesh().positions;
  // A face making an expression: the template with every vertex moved by a
  // deterministic amount of up to 2 mm (the cost does not depend on values).
  Positions face = base;
  for (int64_t i = 0; i < face.rows(); ++i) {
    face.row(i).array() += 2.0f * static_cast<float>((i * 7919) % 101) / 101;
  }
  StyleSource style = StyleFromClass{m.expressions().back()};
  if (mode == 1) style = StyleFromMesh{face};
  if (mode == 2) style = StyleFromChange{face, base};
  return TransferRequest{{base}, std::move(style)};
}

void BM_BundleTransferMode(benchmark::State& state) {
  const FaceModel* m = BenchBundle().trained.get();
  if (m == nullptr) {
    state.SkipWithError(BenchBundle().error.c_str());
    return;
  }
  const TransferRequest request = ModeRequest(*m, state.range(0));
  for (auto _ : state) {
    auto out = m->Transfer(request);
    if (!out.ok()) state.SkipWithError("Transfer failed");
    benchmark::DoNotOptimize(out->faces.data());
  }
}
BENCHMARK(BM_BundleTransferMode)
    ->ArgName("mode")
    ->DenseRange(0, 2)
    ->Unit(benchmark::kMillisecond);

void BM_BundleGenerateRig(benchmark::State& state) {
  const FaceModel* m = BenchBundle().trained.get();
  if (m == nullptr) {
    state.SkipWithError(BenchBundle().error.c_str());
    return;
  }
  GenerateRigRequest request;
  request.face = m->template_mesh().positions;
  for (auto _ : state) {
    auto out = m->GenerateRig(request);
    if (!out.ok()) state.SkipWithError("GenerateRig failed");
    benchmark::DoNotOptimize(out->data());
  }
  state.counters["shapes"] = static_cast<double>(m->expressions().size());
}
BENCHMARK(BM_BundleGenerateRig)->Unit(benchmark::kMillisecond);

// Runs one function at a time on a persistent std::thread and returns the
// seconds it took there.
class Worker {
 public:
  explicit Worker(bool init_threads)
      : thread_([this, init_threads] { Loop(init_threads); }) {}
  ~Worker() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  double Run(std::function<void()> fn) {
    std::unique_lock<std::mutex> lock(mu_);
    job_ = std::move(fn);
    done_ = false;
    cv_.notify_all();
    cv_.wait(lock, [this] { return done_; });
    return seconds_;
  }

 private:
  void Loop(bool init_threads) {
    if (init_threads) at::set_num_threads(at::get_num_threads());
    std::unique_lock<std::mutex> lock(mu_);
    while (true) {
      cv_.wait(lock, [this] { return stop_ || job_ != nullptr; });
      if (stop_) return;
      std::function<void()> fn = std::move(job_);
      job_ = nullptr;
      lock.unlock();
      const auto start = std::chrono::steady_clock::now();
      fn();
      const std::chrono::duration<double> d =
          std::chrono::steady_clock::now() - start;
      lock.lock();
      seconds_ = d.count();
      done_ = true;
      cv_.notify_all();
    }
  }

  std::mutex mu_;
  std::condition_variable cv_;
  std::function<void()> job_;
  bool done_ = false, stop_ = false;
  double seconds_ = 0;
  std::thread thread_;
};

void BM_BundleTransferOnWorker(benchmark::State& state) {
  // $FACETUNE_BENCH_BUNDLE's model, else the test bundle's.
  const FaceModel* m = BenchBundle().trained.get();
  if (m == nullptr) m = &Model();
  const TransferRequest request{{m->template_mesh().positions},
                                StyleFromClass{m->expressions().back()}};
  Worker worker(state.range(0) != 0);
  bool ok = true;
  for (auto _ : state) {
    state.SetIterationTime(
        worker.Run([&] { ok &= m->Transfer(request).ok(); }));
  }
  if (!ok) state.SkipWithError("Transfer failed");
}
BENCHMARK(BM_BundleTransferOnWorker)
    ->Arg(0)
    ->Arg(1)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

void BM_GeneratorOnly(benchmark::State& state) {
  Model();
  const BundleContents& c = testing::IctTestModel().contents;
  Generator g = testing::IctTestGenerator();
  const int64_t b = state.range(0);
  c10::InferenceMode guard;
  // The same normalized faces as BM_Transfer's.
  auto tensor = [](const Positions& p) {
    return at::from_blob(const_cast<float*>(p.data()), {1, p.rows(), 3})
        .clone();
  };
  const at::Tensor mean = tensor(c.mean), std = tensor(c.std);
  std::vector<at::Tensor> faces;
  for (const Positions& p : Faces(b)) faces.push_back(tensor(p));
  const at::Tensor x = (at::cat(faces) - mean) / std;
  const at::Tensor s = (tensor(testing::IctTestModel().faces[5]) - mean) / std;
  for (auto _ : state) {
    const at::Tensor code = g->style(s).expand({b, 4}).contiguous();
    const at::Tensor y = g->decode(g->content(x), code);
    benchmark::DoNotOptimize(y.data_ptr());
  }
}
BENCHMARK(BM_GeneratorOnly)->Arg(1)->Arg(8)->Unit(benchmark::kMillisecond);

void BM_BundleWrite(benchmark::State& state) {
  const BundleContents& c = testing::IctTestModel().contents;
  const std::string path = testing::TempDir() + "/bench.ftb";
  for (auto _ : state) {
    if (!WriteBundle(path, c).ok()) state.SkipWithError("WriteBundle failed");
  }
  state.counters["bytes"] = static_cast<double>(*RegularFileSize(path));
  size_t spirals = 0;
  for (const std::string& s : c.level_spirals) spirals += s.size();
  state.counters["hierarchy"] = static_cast<double>(c.hierarchy.size());
  state.counters["spirals"] = static_cast<double>(spirals);
  state.counters["weights"] = static_cast<double>(c.generator_weights.size());
  int64_t params = 0, buffers = 0;
  Generator g = testing::IctTestGenerator();
  for (const at::Tensor& t : g->parameters()) params += t.numel();
  for (const at::Tensor& t : g->buffers()) buffers += t.numel();
  state.counters["params"] = static_cast<double>(params);
  state.counters["buffers"] = static_cast<double>(buffers);
}
BENCHMARK(BM_BundleWrite)->Unit(benchmark::kMillisecond);

void BM_BundleRead(benchmark::State& state) {
  const BundleContents& c = testing::IctTestModel().contents;
  const std::string path = testing::TempDir() + "/bench-read.ftb";
  if (!WriteBundle(path, c).ok()) state.SkipWithError("WriteBundle failed");
  for (auto _ : state) {
    auto r = ReadBundle(path);
    if (!r.ok()) state.SkipWithError("ReadBundle failed");
    benchmark::DoNotOptimize(r->generator_weights.data());
  }
  state.counters["bytes"] = static_cast<double>(*RegularFileSize(path));
}
BENCHMARK(BM_BundleRead)->Unit(benchmark::kMillisecond);

// ReadBundle of $FACETUNE_BENCH_BUNDLE's contents written uncompressed
// (arg 0) and compressed, format version 3 (arg 1), in the same run: what
// the compression costs a load.
void BM_BenchBundleRead(benchmark::State& state) {
  const char* bench = std::getenv("FACETUNE_BENCH_BUNDLE");
  if (bench == nullptr) {
    state.SkipWithError("set FACETUNE_BENCH_BUNDLE to a model bundle (.ftb)");
    return;
  }
  auto contents = ReadBundle(bench);
  if (!contents.ok()) {
    state.SkipWithError(std::string(contents.status().message()).c_str());
    return;
  }
  contents->compressed = state.range(0) == 1;
  const std::string path = testing::TempDir() + "/bench-bundle-copy.ftb";
  if (!WriteBundle(path, *contents).ok()) {
    state.SkipWithError("WriteBundle failed");
    return;
  }
  for (auto _ : state) {
    auto r = ReadBundle(path);
    if (!r.ok()) state.SkipWithError("ReadBundle failed");
    benchmark::DoNotOptimize(r->generator_weights.data());
  }
  state.counters["bytes"] = static_cast<double>(*RegularFileSize(path));
}
BENCHMARK(BM_BenchBundleRead)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5);

void BM_Create(benchmark::State& state) {
  const BundleContents& c = testing::IctTestModel().contents;
  for (auto _ : state) {
    auto m = FaceModel::Create(c);
    if (!m.ok()) state.SkipWithError("Create failed");
    benchmark::DoNotOptimize(m->get());
  }
}
BENCHMARK(BM_Create)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace facetune

int main(int argc, char** argv) {
  // Keep large tensors in the heap instead of fresh mmaps.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  // As facetune-server (server/main.cc): without it a model call on
  // another thread than main ran 4x slower here (freed tensor memory went
  // back to the kernel after each call; BM_BundleTransferOnWorker).
  // FACETUNE_BENCH_DEFAULT_MALLOC=1 leaves it out, to see it.
  if (std::getenv("FACETUNE_BENCH_DEFAULT_MALLOC") == nullptr) {
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
  }
  at::set_num_threads(1);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
