#include "client/retarget.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/glob.h"
#include "client/live_link_csv.h"
#include "client/retarget_stream.h"
#include "client/rig_glb.h"
#include "core/data/arkit_names.h"
#include "core/data/rig_export.h"
#include "core/mesh/draco_codec.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"

namespace facetune::client {
namespace {

namespace fs = std::filesystem;

// "retarget: 120/600 frames, 212 fps" (redrawn on a terminal every 100 ms).
class ProgressLine {
 public:
  ProgressLine(std::ostream& out, bool terminal, size_t total)
      : out_(out), terminal_(terminal), total_(total) {}
  void Frame(int64_t done, double seconds) {
    if (!terminal_) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < std::chrono::milliseconds(100) &&
        static_cast<size_t>(done) < total_) {
      return;
    }
    last_ = now;
    out_ << "\r\033[Kretarget: " << done << "/" << total_ << " frames"
         << absl::StrFormat(", %.0f fps", done / std::max(seconds, 1e-9))
         << std::flush;
  }
  void Summary(const RetargetStats& s, const v1::ModelRef& model,
               const std::string& out) {
    if (terminal_) out_ << "\r\033[K";
    out_ << absl::StrFormat(
        "retarget: %d frames in %.2f s (%.0f fps), %d dropped, %d resumed "
        "stream(s), model %s v%d -> %s\n",
        s.frames_answered, s.seconds,
        s.frames_answered / std::max(s.seconds, 1e-9), s.frames_dropped,
        s.resumes, model.name(), model.version(), out);
  }

 private:
  std::ostream& out_;
  const bool terminal_;
  const size_t total_;
  std::chrono::steady_clock::time_point last_{};
};

absl::StatusOr<v1::RetargetSession> Session(FaceTuneClient& client,
                                            const RetargetCommand& c) {
  v1::RetargetSession s;
  *s.mutable_model() = Ref(c.model);
  ASSIGN_OR_RETURN(*s.mutable_avatar()->mutable_draco(),
                   client.ReadWireMesh(c.target, s.model()));
  if (!c.performer_neutral.empty()) {
    ASSIGN_OR_RETURN(*s.mutable_performer_neutral()->mutable_draco(),
                     client.ReadWireMesh(c.performer_neutral, s.model()));
  }
  SetOutput(c.output_options, s.mutable_output());
  if (c.smoothing) s.mutable_smoothing();
  s.set_fps(c.fps);
  s.set_latest_only(c.latest_only);
  return s;
}

// The take as an animated .glb of the avatar's rig.
absl::Status WriteAnimatedRig(FaceTuneClient& client, const RetargetCommand& c,
                              const WeightTake& take) {
  v1::GenerateRigRequest request;
  *request.mutable_model() = Ref(c.model);
  ASSIGN_OR_RETURN(*request.mutable_face()->mutable_draco(),
                   client.ReadWireMesh(c.target, request.model()));
  request.mutable_output()->set_position_bits(0);  // float: export quantizes
  ASSIGN_OR_RETURN(const v1::GenerateRigResponse rig,
                   client.GenerateRig(request));
  std::vector<std::string> names;
  std::vector<Positions> shapes;
  for (const v1::RigShape& s : rig.shapes()) {
    ASSIGN_OR_RETURN(const Mesh m, client.DecodeWireMesh(s.mesh(), rig.model(),
                                                         s.expression()));
    names.push_back(s.expression());
    shapes.push_back(m.positions);
  }
  ASSIGN_OR_RETURN(const auto tmpl, client.Template(rig.model()));
  RigExportOptions o;
  const std::vector<std::string>& ict = IctExpressionNames();
  const bool has_ict = std::all_of(ict.begin(), ict.end(), [&](const auto& n) {
    return std::find(names.begin(), names.end(), n) != names.end();
  });
  o.names = has_ict ? RigNames::kArkit : RigNames::kModel;
  o.animation.names = take.names;
  o.animation.weights = take.weights;
  for (size_t f = 0; f < take.weights.size(); ++f) {
    o.animation.times.push_back(static_cast<float>(f / c.fps));
  }
  ASSIGN_OR_RETURN(const std::string glb,
                   ExportRigGlb(names, shapes, tmpl->mesh.triangles, o));
  return WriteFileAtomically(c.out, glb);
}

}  // namespace

absl::Status RunRetarget(FaceTuneClient& client, const RetargetCommand& c,
                         std::ostream& progress) {
  if (c.frames.empty() == c.weights_csv.empty()) {
    return absl::InvalidArgumentError("give one of --frames or --weights");
  }
  if (!(c.fps > 0)) {
    return absl::InvalidArgumentError("--fps must be > 0");
  }
  std::vector<v1::RetargetFrame> frames;
  std::vector<std::string> outputs;  // one per frame
  ASSIGN_OR_RETURN(v1::RetargetSession session, Session(client, c));
  if (!c.weights_csv.empty()) {
    ASSIGN_OR_RETURN(const WeightTake take, ReadLiveLinkCsv(c.weights_csv));
    if (IsGlbPath(c.out)) return WriteAnimatedRig(client, c, take);
    for (const std::string& n : take.names) session.add_weight_names(n);
    for (size_t f = 0; f < take.weights.size(); ++f) {
      v1::RetargetFrame& frame = frames.emplace_back();
      frame.set_index(static_cast<int64_t>(f));
      frame.mutable_weights()->mutable_values()->Add(take.weights[f].begin(),
                                                     take.weights[f].end());
      outputs.push_back(absl::StrFormat("frame_%06d.%s", f, c.format));
    }
  } else {
    ASSIGN_OR_RETURN(const std::vector<std::string> files,
                     ListInputFiles(c.frames));
    if (files.empty()) {
      return absl::NotFoundError(
          absl::StrCat(c.frames, ": no mesh files (a directory or a glob)"));
    }
    for (size_t f = 0; f < files.size(); ++f) {
      v1::RetargetFrame& frame = frames.emplace_back();
      frame.set_index(static_cast<int64_t>(f));
      ASSIGN_OR_RETURN(*frame.mutable_face()->mutable_draco(),
                       client.ReadWireMesh(files[f], session.model()));
      outputs.push_back(
          absl::StrCat(fs::path(files[f]).stem().string(), ".", c.format));
    }
  }
  RETURN_IF_ERROR(MakeDirectory(c.out));
  ProgressLine line(progress, c.terminal, frames.size());
  RetargetStats stats;
  v1::ModelRef served;
  const auto start = std::chrono::steady_clock::now();
  RETURN_IF_ERROR(RunRetargetStream(
      client, session, frames,
      [&](const v1::RetargetFrameResult& r,
          const v1::ModelRef& model) -> absl::Status {
        if (r.index() < 0 || r.index() >= static_cast<int64_t>(frames.size())) {
          return absl::InternalError(
              absl::StrCat("Retarget answered unknown frame ", r.index()));
        }
        served = model;
        RETURN_IF_ERROR(client.WriteWireMesh(
            r.mesh(), model, (fs::path(c.out) / outputs[r.index()]).string()));
        line.Frame(stats.frames_answered + 1,
                   std::chrono::duration<double>(
                       std::chrono::steady_clock::now() - start)
                       .count());
        return absl::OkStatus();
      },
      &stats));
  line.Summary(stats, served, c.out);
  return absl::OkStatus();
}

}  // namespace facetune::client
