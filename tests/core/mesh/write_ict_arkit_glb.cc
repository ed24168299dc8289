// Writes ICT-FaceKit's own 53 shapes (FACETUNE_DATA_DIR) as an ARKit-named
// .glb rig of 51 targets over its neutral: what offset copy of ICT's shapes
// gives, for the glTF-Validator and three.js tests (tests/client/
// rig_glb_e2e_test.sh).
//
//   write_ict_arkit_glb OUT.glb [--float | --meshopt]
// (default quantized; --meshopt: quantized and EXT_meshopt_compression)
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "core/data/arkit_names.h"
#include "core/mesh/gltf_rig.h"
#include "core/mesh/mesh_io.h"
#include "core/util/file.h"
#include "tests/testing/test_data.h"

int main(int argc, char** argv) {
  using namespace facetune;
  const std::string flag = argc == 3 ? argv[2] : "";
  if (argc < 2 || argc > 3 ||
      (!flag.empty() && flag != "--float" && flag != "--meshopt")) {
    std::fprintf(stderr,
                 "usage: write_ict_arkit_glb OUT.glb [--float | --meshopt]\n");
    return 2;
  }
  const Mesh& neutral = testing::IctNeutral();
  std::vector<RigShape> ict;
  for (const std::string& n : IctExpressionNames()) {
    auto m = ReadMesh(testing::IctDataDir() + "/expression/" + n + ".obj");
    if (!m.ok()) {
      std::fprintf(stderr, "%s\n", m.status().ToString().c_str());
      return 1;
    }
    ict.push_back({n, m->positions});
  }
  auto arkit = IctRigToArkit(neutral.positions, ict);
  GlbRigOptions options;
  options.quantize = flag != "--float";
  options.meshopt = flag == "--meshopt";
  options.omitted_names = ArkitNamesWithoutIctShape();
  absl::StatusOr<std::string> glb =
      arkit.ok() ? EncodeRigGlb(neutral, *arkit, options)
                 : absl::StatusOr<std::string>(arkit.status());
  absl::Status s = glb.ok() ? WriteFileAtomically(argv[1], *glb) : glb.status();
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.ToString().c_str());
    return 1;
  }
  std::printf("%s: %zu bytes, %zu targets\n", argv[1], glb->size(),
              arkit->size());
  return 0;
}
