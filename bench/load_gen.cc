// facetune-loadgen: a closed-loop load generator for facetune-server's
// Transfer (figures in docs/performance.md).
//
//   facetune-loadgen --server-binary build/release/server/facetune-server
//       --model-repository /models --threads 2 --concurrency 1,2,8
//       --duration 10 --warmup 2 --rounds 3 --json out.json
//   facetune-loadgen --target 127.0.0.1:8080 --bundle model.ftb ...
//
// Either loads a running server (--target) or starts the real facetune-server
// binary itself on a loopback port (--server-binary, --model-repository) and
// samples its resident memory (/proc/PID/status VmRSS, VmHWM) before, during
// and after the load.
//
// Each round measures, one after the other so that they never compete for
// the CPUs:
//   1. the in-process model call: FaceModel::Transfer on the same bundle and
//      the same input (the request's Draco bytes decoded as the server
//      decodes them), with the same libtorch thread count, called back to
//      back; plus the Draco decode of the request and encode of the response
//      that the server does around it;
//   2. for each --concurrency level N: N client threads, each with one
//      outstanding Transfer at a time (closed loop) on one channel, for
//      --warmup seconds (discarded) and then --duration seconds.
// Latencies are kept per status code (exact percentiles from every sample,
// and a log-bucket histogram in the JSON). Throughput is the OK calls that
// completed inside the measured window, divided by its length. Ratios
// (overhead over the model call, throughput of N over 1) are computed within
// each round and their median over rounds is reported: the machine is shared
// and noisy, so a round's figures are only compared with the same round's.
//
// Output: a table on stdout and, with --json, every figure in a JSON file.
// Exit status: 0 on success, 1 on a setup error or when a level got fewer
// than --min-ok OK calls, 2 on a bad command line.
//
// This file holds the command line; the rest: load_gen_run.h (one run),
// load_gen_server.h (the started server), load_gen_workload.h (the request),
// load_gen_loop.h (the closed loop), load_gen_baseline.h (the in-process
// call), load_gen_report.h (tables and JSON), latency_stats.h, proc_stats.h.
#include <malloc.h>

#include <cstdio>
#include <optional>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "bench/load_gen_options.h"
#include "bench/load_gen_run.h"
#include "core/mesh/mesh_io.h"
#include "core/util/mutex_mode.h"

namespace facetune::bench {
namespace {

// Which server: a running one or the binary started here.
void AddServerFlags(CLI::App& app, LoadGenOptions& o) {
  app.add_option("--target", o.target,
                 "host:port of a running server (plaintext)");
  app.add_option("--server-binary", o.server_binary,
                 "facetune-server binary to start on 127.0.0.1");
  app.add_option("--model-repository", o.model_repository,
                 "the started server's model repository (also where the "
                 "in-process bundle is found)");
  app.add_option("--server-log", o.server_log,
                 "file for the started server's output (default: a temporary "
                 "file)");
  app.add_option("--threads", o.threads,
                 "libtorch threads of the started server (--threads) and of "
                 "the in-process call; 0 = CPUs in the affinity mask")
      ->capture_default_str();
  app.add_option("--workers", o.workers,
                 "the started server's --workers; 0 = its default")
      ->capture_default_str();
  app.add_option("--server-arg", o.server_args,
                 "extra argument for the started server (repeatable)");
}

// The model, the in-process baseline and the request.
void AddWorkloadFlags(CLI::App& app, LoadGenOptions& o) {
  app.add_option("--model", o.model, "model name (default: the first listed)");
  app.add_option("--version", o.version, "model version (0 = newest)");
  app.add_option("--bundle", o.bundle,
                 "bundle of the in-process baseline (default: found in "
                 "--model-repository)");
  app.add_flag("!--no-model-baseline", o.model_baseline,
               "skip the in-process model call");
  app.add_option("--content", o.content,
                 "content face, any mesh file of the model's topology "
                 "(default: FACETUNE_DATA_DIR/neutral.obj, the ICT template)");
  app.add_option("--expression", o.expression,
                 "target class (default: the first that is not neutral)");
  app.add_option("--style-mesh", o.style_mesh,
                 "target style from this face instead of a class");
  app.add_option("--style-neutral", o.style_neutral,
                 "with --style-mesh: that person's neutral face; the request "
                 "sends the change from it (Style.change, support 0.2 mm)");
  app.add_option("--input-bits", o.input_bits,
                 "request position quantization (bits)")
      ->check(CLI::Range(0, 30))
      ->capture_default_str();
  app.add_flag("--compact", o.compact,
               "entropy-coded meshes both ways (OutputOptions.compact); "
               "default: fixed-width");
  // -1 leaves o.output_bits unset.
  app.add_option_function<int>(
         "--output-bits",
         [&o](int bits) {
           o.output_bits = bits >= 0 ? std::optional<int>(bits) : std::nullopt;
         },
         "request OutputOptions.position_bits (0 = raw float32); -1 "
         "= unset, the server's 15")
      ->check(CLI::Range(-1, 30))
      ->default_str("-1");
}

// Levels, windows, rounds, deadlines and sampling.
void AddLoadFlags(CLI::App& app, LoadGenOptions& o) {
  app.add_option("--concurrency", o.concurrency,
                 "outstanding calls per level, e.g. 1,2,8")
      ->delimiter(',')
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  app.add_option("--duration", o.duration_s, "measured seconds per level")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--warmup", o.warmup_s, "unrecorded seconds before each level")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--model-seconds", o.model_seconds,
                 "seconds of in-process calls per round; 0 = --duration")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--model-gap-ms", o.model_gap_ms,
                 "untimed sleep before each in-process call")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--rounds", o.rounds,
                 "repetitions of (in-process, every level); ratios are per "
                 "round, then the median")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--deadline", o.deadline_s, "per-call deadline, seconds")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--rss-interval", o.rss_interval_s,
                 "seconds between server VmRSS samples")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
}

// What is written and checked, and the optional extra measurements.
void AddReportFlags(CLI::App& app, LoadGenOptions& o) {
  app.add_option("--json", o.json_path, "write every figure to this file");
  app.add_flag("--histogram", o.print_histogram,
               "print the latency histograms on stdout too");
  app.add_flag("--paired", o.paired,
               "follow each in-process call with one Transfer over gRPC "
               "(the server idle in between)");
  app.add_flag("--codec-sweep", o.codec_sweep,
               "also time positions-only Draco at other bits and speeds");
  app.add_option("--streams", o.streams,
                 "streaming mode: Retarget streams open at once per level, "
                 "e.g. 1,4 (no unary load, no in-process baseline)")
      ->delimiter(',')
      ->check(CLI::Range(1, 1024));
  app.add_option("--fps", o.stream_fps,
                 "streaming mode: frames per second per stream; 0 = as fast "
                 "as flow control allows")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--frames", o.stream_frames,
                 "streaming mode: mesh (the performer's face) or weights "
                 "(blendshape weights of every class)")
      ->check(CLI::IsMember({"mesh", "weights"}))
      ->capture_default_str();
  app.add_flag("--latest-only", o.latest_only,
               "streaming mode: sessions skip stale queued frames");
  app.add_option("--min-ok", o.min_ok,
                 "exit 1 when a level gets fewer OK calls")
      ->capture_default_str();
}

}  // namespace
}  // namespace facetune::bench

int main(int argc, char** argv) {
  facetune::DisableMutexDeadlockDetection();  // core/util/mutex_mode.h
  // As facetune-server does: tensors from the heap, not fresh mmaps.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  facetune::bench::LoadGenOptions o;
  CLI::App app{
      "facetune-loadgen: closed-loop Transfer load on facetune-server (a "
      "running one, --target, or the binary started here on loopback, "
      "--server-binary) at fixed concurrency levels, against the in-process "
      "FaceModel::Transfer on the same bundle and input; latency by status "
      "code, throughput, server RSS. See docs/performance.md."};
  facetune::bench::AddServerFlags(app, o);
  facetune::bench::AddWorkloadFlags(app, o);
  facetune::bench::AddLoadFlags(app, o);
  facetune::bench::AddReportFlags(app, o);
  CLI11_PARSE(app, argc, argv);
  if (o.target.empty() == o.server_binary.empty()) {
    std::fprintf(stderr, "give exactly one of --target and --server-binary\n");
    return 2;
  }
  if (!o.server_binary.empty() && o.model_repository.empty()) {
    std::fprintf(stderr, "--server-binary needs --model-repository\n");
    return 2;
  }
  facetune::QuietMeshIoInfoLog();
  const absl::Status s = facetune::bench::Run(o);
  if (!s.ok()) {
    std::fprintf(stderr, "facetune-loadgen: %s\n", s.ToString().c_str());
    return 1;
  }
  return 0;
}
