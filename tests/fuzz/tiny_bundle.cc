#include "tests/fuzz/tiny_bundle.h"

#include <torch/serialize.h>
#include <torch/utils.h>

#include <cmath>
#include <sstream>
#include <utility>

#include "core/model/architecture.h"
#include "core/nn/facetune_gan.h"
#include "core/topology/hierarchy.h"
#include "core/topology/serialize.h"
#include "core/topology/spiral.h"
#include "core/util/status_macros.h"

namespace facetune::fuzzing {

Mesh TinyTemplate() {
  const int n = kTinyGridSide;
  Mesh m;
  m.positions.resize(n * n, 3);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      const float x = 10.0f * c, y = 10.0f * r;
      const float z =
          20.0f *
          std::exp(-((x - 55) * (x - 55) + (y - 55) * (y - 55)) / 1800.0f);
      m.positions.row(r * n + c) << x, y, z;
    }
  }
  m.triangles.resize(2 * (n - 1) * (n - 1), 3);
  int f = 0;
  for (int r = 0; r + 1 < n; ++r) {
    for (int c = 0; c + 1 < n; ++c) {
      const int a = r * n + c, b = a + 1, d = a + n, e = d + 1;
      m.triangles.row(f++) << a, b, e;
      m.triangles.row(f++) << a, e, d;
    }
  }
  return m;
}

std::vector<Positions> TinyFaces() {
  const Mesh mesh = TinyTemplate();
  std::vector<Positions> faces;
  for (int k = 0; k < 4; ++k) {
    Positions p = mesh.positions;
    for (int64_t i = 0; i < p.rows(); ++i) {
      for (int d = 0; d < 3; ++d) {
        const float phase = 0.05f * (k + 1) * mesh.positions(i, (d + 1) % 3);
        p(i, d) += (k == 0 ? 0.0f : 2.0f) * std::sin(phase + 0.7f * k + d);
      }
    }
    faces.push_back(std::move(p));
  }
  return faces;
}

absl::StatusOr<BundleContents> TinyBundle(int64_t version, bool residual) {
  BundleContents c;
  c.name = kTinyModelName;
  c.version = version;
  c.template_mesh = TinyTemplate();
  BundleArchitecture& a = c.architecture;
  a.channels = {8, 8};
  a.hidden = 16;
  a.mapping = {16, 16};
  a.hierarchy_levels = 2;
  a.residual = residual;
  HierarchyOptions ho;
  ho.levels = a.hierarchy_levels;
  ho.factor = a.hierarchy_factor;
  ASSIGN_OR_RETURN(const MeshHierarchy h, BuildHierarchy(c.template_mesh, ho));
  SpiralOptions so;
  so.length = a.spiral_length;
  so.dilation = a.spiral_dilation;
  ASSIGN_OR_RETURN(const std::vector<Spirals> spirals,
                   ComputeHierarchySpirals(h, so));
  c.hierarchy = SerializeHierarchy(h);
  for (const Spirals& s : spirals) {
    c.level_spirals.push_back(SerializeSpirals(s));
  }

  const std::vector<Positions> faces = TinyFaces();
  const int64_t v = c.template_mesh.num_vertices();
  c.mean = Positions::Zero(v, 3);
  for (const Positions& f : faces) c.mean += f;
  c.mean /= static_cast<float>(faces.size());
  c.std = Positions::Constant(v, 3, 0.5f);
  c.expressions = {"neutral", "smile", "jaw_open"};
  c.neutral_expression = 0;
  c.class_styles = {{0.1f, -0.2f, 0.05f, 0.3f},
                    {1.0f, -0.5f, 0.25f, 0.1f},
                    {-1.0f, 0.5f, 0.3f, -0.2f}};
  c.training_config_json = R"({"epochs": 0, "note": "untrained fuzz model"})";
  c.evaluation_json = "{}";

  ASSIGN_OR_RETURN(const auto topo, MakeNetTopology(h, spirals));
  torch::manual_seed(11);
  Generator generator(topo, GeneratorOptionsFrom(a));
  generator->eval();
  std::ostringstream out;
  torch::save(generator, out);
  c.generator_weights = out.str();
  return c;
}

}  // namespace facetune::fuzzing
