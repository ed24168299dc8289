#include "tests/core/model/test_model.h"

#include <torch/serialize.h>
#include <torch/utils.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "core/model/architecture.h"
#include "core/topology/hierarchy.h"
#include "core/topology/serialize.h"
#include "core/topology/spiral.h"
#include "tests/core/model/test_generator.h"
#include "tests/testing/test_data.h"

namespace facetune::testing {
namespace {

template <typename T>
T OrDie(absl::StatusOr<T> v, const char* what) {
  if (!v.ok()) {
    std::fprintf(stderr, "IctTestModel: %s: %s\n", what,
                 std::string(v.status().message()).c_str());
    std::abort();
  }
  return *std::move(v);
}

struct Built {
  TestModel model;
  Generator generator{nullptr};
};

Built Build() {
  Built b;
  BundleContents& c = b.model.contents;
  const Mesh& mesh = IctNeutral();
  c.name = "test-ict";
  c.version = 3;
  c.template_mesh = mesh;
  c.architecture.channels = {32, 32, 32, 64};
  c.architecture.mapping = {128, 128, 16};
  HierarchyOptions ho;
  ho.levels = c.architecture.hierarchy_levels;
  ho.factor = c.architecture.hierarchy_factor;
  const MeshHierarchy h = OrDie(BuildHierarchy(mesh, ho), "hierarchy");
  SpiralOptions so;
  so.length = c.architecture.spiral_length;
  so.dilation = c.architecture.spiral_dilation;
  const std::vector<Spirals> spirals =
      OrDie(ComputeHierarchySpirals(h, so), "spirals");
  c.hierarchy = SerializeHierarchy(h);
  for (const Spirals& s : spirals)
    c.level_spirals.push_back(SerializeSpirals(s));

  // Faces: the template plus smooth, distinct deformations (a few mm).
  const int64_t v = mesh.num_vertices();
  for (int k = 0; k < 8; ++k) {
    Positions p = mesh.positions;
    for (int64_t i = 0; i < v; ++i) {
      for (int d = 0; d < 3; ++d) {
        const float phase = 0.013f * (k + 1) * mesh.positions(i, (d + 1) % 3);
        p(i, d) += (k == 0 ? 0.0f : 3.0f) * std::sin(phase + 0.7f * k + d);
      }
    }
    b.model.faces.push_back(std::move(p));
  }
  c.mean = Positions::Zero(v, 3);
  for (const Positions& f : b.model.faces) c.mean += f;
  c.mean /= static_cast<float>(b.model.faces.size());
  c.std = Positions::Constant(v, 3, 0.5f);
  Positions var = Positions::Zero(v, 3);
  for (const Positions& f : b.model.faces) {
    var.array() += (f - c.mean).array().square();
  }
  c.std.array() +=
      (var.array() / static_cast<float>(b.model.faces.size())).sqrt();

  c.expressions = {"neutral", "smile", "jaw_open"};
  c.neutral_expression = 0;
  c.class_styles = {{0.1f, -0.2f, 0.05f, 0.3f},
                    {1.0f, -0.5f, 0.25f, 0.1f},
                    {-1.0f, 0.5f, 0.3f, -0.2f}};
  c.training_config_json = R"({"epochs": 0, "note": "untrained test model"})";
  c.evaluation_json = R"({"mean_error_mm": null})";

  const auto topo = OrDie(MakeNetTopology(h, spirals), "topology");
  torch::manual_seed(7);
  b.generator = Generator(topo, GeneratorOptionsFrom(c.architecture));
  b.generator->eval();
  std::ostringstream out;
  torch::save(b.generator, out);
  c.generator_weights = out.str();
  return b;
}

const Built& Get() {
  static const Built* built = new Built(Build());
  return *built;
}

}  // namespace

const TestModel& IctTestModel() { return Get().model; }

Generator IctTestGenerator() { return Get().generator; }

}  // namespace facetune::testing
