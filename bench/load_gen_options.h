// facetune-loadgen's command line (bench/load_gen.cc parses it).
#ifndef FACETUNE_BENCH_LOAD_GEN_OPTIONS_H_
#define FACETUNE_BENCH_LOAD_GEN_OPTIONS_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "client/rpc_client.h"

namespace facetune::bench {

struct LoadGenOptions {
  // A running server, host:port. Empty: start --server-binary.
  std::string target;
  std::string server_binary;
  std::string model_repository;
  std::string server_log;  // the started server's stdout + stderr
  // libtorch intra-op threads of the started server (--threads) and of the
  // in-process model call. 0 = the CPUs in this process's affinity mask.
  int threads = 0;
  // The started server's --workers; 0 = not passed (the server's default:
  // the CPUs in its affinity mask).
  int workers = 0;
  std::vector<std::string> server_args;  // appended to the server's argv
  // Model name and version (empty / 0: the first model ListModels returns,
  // its newest version).
  std::string model;
  int64_t version = 0;
  // Bundle of the in-process baseline; empty: <repository>/<name>/<version>/
  // model.ftb when the repository is known.
  std::string bundle;
  bool model_baseline = true;
  // The content face (empty: the ICT template from FACETUNE_DATA_DIR).
  std::string content;
  // Target style: a class name (empty: the first class that is not neutral),
  // or with --style-mesh a face whose style is used.
  std::string expression;
  std::string style_mesh;
  // With style_mesh: that face's neutral, so that the request sends the
  // change from it (Style.change, the source's support at its default).
  std::string style_neutral;
  // Request quantization, bits: the facetune CLI's default.
  int input_bits = client::ClientOptions().input_position_bits;
  // OutputOptions.position_bits of the request; unset: the server's
  // default, kServerOutputBits.
  std::optional<int> output_bits;
  // Entropy-coded meshes both ways (OutputOptions.compact); false: the
  // fixed-width default of the server and the facetune CLI.
  bool compact = false;
  std::vector<int> concurrency = {1, 2, 8};
  double duration_s = 10;
  double warmup_s = 2;
  double model_seconds = 0;  // in-process measurement; 0 = --duration
  // Sleep before each in-process call (not timed), like the server's idle
  // gap between closed-loop calls, so that the scheduler treats both alike.
  double model_gap_ms = 0;
  int rounds = 1;
  double deadline_s = 30;
  double rss_interval_s = 0.05;
  std::string json_path;
  bool print_histogram = false;
  int64_t min_ok = 0;
  // Also time the positions-only Draco codec at other bits and speeds.
  bool codec_sweep = false;
  // Alternate each in-process call with one Transfer over gRPC.
  bool paired = false;
  // Streaming mode (bench/load_gen_stream.h): Retarget streams open at
  // once, per level; empty: the unary Transfer load.
  std::vector<int> streams;
  double stream_fps = 60;              // frames per second; 0: full speed
  std::string stream_frames = "mesh";  // or "weights"
  bool latest_only = false;
};

}  // namespace facetune::bench

#endif  // FACETUNE_BENCH_LOAD_GEN_OPTIONS_H_
