// service_request_replay: the request fuzzer's entry points without libFuzzer
// (any compiler), for the test suite and for reproducing a finding.
//
//   service_request_replay [--require-ok] PATH...   replay files (directories
//       recursively, in name order) through LLVMFuzzerTestOneInput; print the
//       status codes per RPC. A finding aborts, as in the fuzzer. With
//       --require-ok, exit 1 unless every RPC had at least one OK call (the
//       corpus still reaches the model, e.g. after the tiny template changed).
//   service_request_replay --write-seeds DIR         write the seed corpus
//       (WriteServiceSeeds) into DIR.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tests/fuzz/service_fuzz.h"

namespace {

namespace fs = std::filesystem;
namespace f = facetune::fuzzing;

std::vector<fs::path> Inputs(const std::vector<std::string>& paths) {
  std::vector<fs::path> files;
  for (const std::string& p : paths) {
    if (fs::is_directory(p)) {
      for (const auto& e : fs::recursive_directory_iterator(p)) {
        if (e.is_regular_file()) files.push_back(e.path());
      }
    } else {
      files.emplace_back(p);
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> paths;
  bool require_ok = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--write-seeds" && i + 1 < argc) {
      const int n = f::WriteServiceSeeds(argv[++i]);
      if (n < 0) return 1;
      std::printf("wrote %d seeds under %s\n", n, argv[i]);
      return 0;
    }
    if (a == "--require-ok") {
      require_ok = true;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr,
                   "usage: %s [--require-ok] PATH... | --write-seeds DIR\n",
                   argv[0]);
      return 2;
    } else {
      paths.push_back(a);
    }
  }
  const std::vector<fs::path> files = Inputs(paths);
  if (files.empty()) {
    std::fprintf(stderr, "no inputs\n");
    return 1;
  }
  for (const fs::path& file : files) {
    std::ifstream in(file, std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    if (!in) {
      std::fprintf(stderr, "cannot read %s\n", file.c_str());
      return 1;
    }
    const std::string s = bytes.str();
    LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(s.data()),
                           s.size());
  }
  std::printf("replayed %zu inputs\n", files.size());
  const bool every_rpc_ok = f::PrintServiceFuzzStats(stdout);
  if (require_ok && !every_rpc_ok) {
    std::fprintf(stderr, "--require-ok: an RPC had no OK call\n");
    return 1;
  }
  return 0;
}
