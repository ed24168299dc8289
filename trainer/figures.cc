#include "trainer/figures.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_format.h"
#include "core/render/colormap.h"
#include "core/render/contact_sheet.h"
#include "core/render/image.h"
#include "core/render/png.h"
#include "core/render/rasterizer.h"
#include "core/util/status_macros.h"

namespace facetune::trainer {
namespace {

constexpr int kTile = 256;

Image Render(const Dataset& ds, const Positions& p,
             const std::vector<Eigen::Vector3f>* colors) {
  RenderOptions opt;
  opt.width = kTile;
  opt.height = kTile;
  opt.yaw_deg = 20;
  return RenderMesh(Mesh{p, ds.topology.triangles}, colors, opt);
}

}  // namespace

absl::Status WriteExpressionContactSheet(const Dataset& ds, int subject,
                                         const std::string& path,
                                         float max_mm) {
  const int n = ds.Find(subject, 0);
  if (n < 0) return absl::InvalidArgumentError("subject has no neutral");
  std::vector<Image> tiles;
  std::vector<std::string> labels;
  for (int e = 0; e < static_cast<int>(ds.expressions.size()); ++e) {
    const int i = ds.Find(subject, e);
    if (i < 0) continue;
    const std::vector<Eigen::Vector3f> colors = ErrorColors(
        VertexDistances(ds.samples[i].positions, ds.samples[n].positions),
        max_mm);
    tiles.push_back(Render(ds, ds.samples[i].positions, &colors));
    labels.push_back(absl::StrFormat("%d %s", e + 1, ds.expressions[e]));
  }
  return WritePng(path, WithColorBar(ContactSheet(tiles, labels, 5), max_mm));
}

absl::Status WriteErrorMaps(
    const Dataset& ds, const std::vector<Triplet>& triplets,
    const std::vector<std::vector<NamedPrediction>>& predictions,
    const std::string& path, float max_mm) {
  std::vector<Image> tiles;
  std::vector<std::string> labels;
  int columns = 0;
  for (size_t t = 0; t < triplets.size(); ++t) {
    const Triplet& q = triplets[t];
    const int cn = ds.Find(q.content_subject, 0);
    const int gt = ds.Find(q.content_subject, q.expression);
    const int ss = ds.Find(q.style_subject, q.expression);
    if (cn < 0 || gt < 0 || ss < 0) {
      return absl::InvalidArgumentError(
          "error map triplet refers to missing samples");
    }
    const Positions& truth = ds.samples[gt].positions;
    tiles.push_back(Render(ds, ds.samples[ss].positions, nullptr));
    labels.push_back(absl::StrFormat("style %s", ds.subjects[q.style_subject]));
    tiles.push_back(Render(ds, ds.samples[cn].positions, nullptr));
    labels.push_back(
        absl::StrFormat("content %s", ds.subjects[q.content_subject]));
    tiles.push_back(Render(ds, truth, nullptr));
    labels.push_back(
        absl::StrFormat("truth: %s", ds.expressions[q.expression]));
    for (const NamedPrediction& p : predictions[t]) {
      const std::vector<float> err = VertexDistances(p.positions, truth);
      const std::vector<Eigen::Vector3f> colors = ErrorColors(err, max_mm);
      tiles.push_back(Render(ds, p.positions, &colors));
      labels.push_back(
          absl::StrFormat("%s %.2f mm", p.label, Avd(p.positions, truth)));
    }
    columns = 3 + static_cast<int>(predictions[t].size());
  }
  if (tiles.empty()) return absl::InvalidArgumentError("no triplets to draw");
  return WritePng(path,
                  WithColorBar(ContactSheet(tiles, labels, columns), max_mm));
}

absl::Status WriteTransferErrorMaps(
    const Dataset& ds, const std::vector<Triplet>& triplets, int per_expression,
    int rows, const std::vector<LabelledTransfer>& methods,
    const std::string& path) {
  std::vector<Triplet> shown;
  std::vector<std::vector<NamedPrediction>> preds;
  const int stride = std::max(1, per_expression) * 4;
  for (size_t i = 0;
       i < triplets.size() && static_cast<int>(shown.size()) < rows;
       i += stride) {
    const Triplet& t = triplets[i];
    TransferInputs in{
        &ds.samples[ds.Find(t.content_subject, 0)].positions,
        &ds.samples[ds.Find(t.style_subject, t.expression)].positions,
        &ds.samples[ds.Find(t.style_subject, 0)].positions, t.content_subject,
        t.expression};
    std::vector<NamedPrediction> row;
    for (const LabelledTransfer& m : methods) {
      ASSIGN_OR_RETURN(Positions p, m.transfer(in));
      row.push_back({m.label, std::move(p)});
    }
    shown.push_back(t);
    preds.push_back(std::move(row));
  }
  return WriteErrorMaps(ds, shown, preds, path);
}

}  // namespace facetune::trainer
