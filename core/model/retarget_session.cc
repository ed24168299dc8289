#include "core/model/retarget_session.h"

#include <ATen/ATen.h>
#include <c10/core/InferenceMode.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/data/arkit_names.h"
#include "core/model/generator_loading.h"
#include "core/model/model_state.h"
#include "core/util/status_macros.h"

namespace facetune {

using internal::FaceModelState;

struct RetargetSession::State {
  std::shared_ptr<const FaceModel> model;
  const FaceModelState* s = nullptr;  // the model's
  RetargetOptions options;
  Positions avatar;      // [V, 3] mm
  at::Tensor x;          // [1, V, 3] the avatar, normalized
  at::Tensor content;    // [1, C] the avatar's content code
  at::Tensor own;        // [1, S] the avatar's own style code
  at::Tensor reference;  // [1, S] performer's neutral code, or the class's
  std::optional<OneEuroFilter> filter;
  bool has_last = false;
  int64_t last_index = 0;
  // Weight frames: the rig's neutral [3V] and one delta column per driven
  // class [3V, K]; weight i drives the columns drives[i].
  Eigen::VectorXf rig_neutral;
  Eigen::MatrixXf rig_deltas;
  std::vector<std::vector<int>> drives;
  std::vector<std::string> unused_names;
};

namespace {

absl::Status CheckOptions(const RetargetOptions& o) {
  if (!std::isfinite(o.alpha)) {
    return absl::InvalidArgumentError("alpha must be finite");
  }
  if (!std::isfinite(o.support_mm) || o.support_mm < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "support_mm must be finite and >= 0 (0 = off), got ", o.support_mm));
  }
  if (!std::isfinite(o.fps) || o.fps <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("fps must be finite and > 0, got ", o.fps));
  }
  if (o.smoothing.has_value()) {
    const OneEuroOptions& f = *o.smoothing;
    if (!(f.min_cutoff_hz > 0) || !(f.d_cutoff_hz > 0) || !(f.beta >= 0) ||
        !std::isfinite(f.min_cutoff_hz) || !std::isfinite(f.d_cutoff_hz) ||
        !std::isfinite(f.beta)) {
      return absl::InvalidArgumentError(
          "smoothing: min_cutoff_hz and d_cutoff_hz must be finite and > 0, "
          "beta finite and >= 0");
    }
  }
  return absl::OkStatus();
}

// The classes (indices into `classes`) that weight `name` drives: the class
// of that name, else the ICT classes of that ARKit name (a leading capital,
// as Live Link Face writes them, is accepted). Empty for an ARKit name the
// model has no shape for; InvalidArgument for any other name.
absl::StatusOr<std::vector<int>> DrivenClasses(
    const std::vector<std::string>& classes, std::string name, size_t i) {
  for (int pass = 0; pass < 2; ++pass) {
    const auto it = std::find(classes.begin(), classes.end(), name);
    if (it != classes.end()) return std::vector<int>{int(it - classes.begin())};
    if (!name.empty()) name[0] = std::tolower(name[0]);
  }
  std::vector<int> driven;
  for (size_t k = 0; k < classes.size(); ++k) {
    if (ArkitNameOfIct(classes[k]) == name) driven.push_back(int(k));
  }
  const std::vector<std::string>& arkit = ArkitBlendshapeNames();
  if (driven.empty() &&
      std::find(arkit.begin(), arkit.end(), name) == arkit.end()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "weight_names[", i, "]: '", name,
        "' is neither an expression class of the model nor an ARKit "
        "blendshape name"));
  }
  return driven;
}

// The avatar's rig as a neutral and delta columns for the weight names.
absl::Status BuildRig(const FaceModel& model, const Positions& avatar,
                      const RetargetOptions& o, Eigen::VectorXf* neutral,
                      Eigen::MatrixXf* deltas,
                      std::vector<std::vector<int>>* drives,
                      std::vector<std::string>* unused) {
  const std::vector<std::string>& classes = model.expressions();
  std::vector<int> column_of(classes.size(), -1);
  int driven_classes = 0;
  for (size_t i = 0; i < o.weight_names.size(); ++i) {
    ASSIGN_OR_RETURN(std::vector<int> driven,
                     DrivenClasses(classes, o.weight_names[i], i));
    if (driven.empty()) unused->push_back(o.weight_names[i]);
    std::vector<int> columns;
    for (const int k : driven) {
      if (column_of[k] < 0) {
        column_of[k] = driven_classes++;
      }
      columns.push_back(column_of[k]);
    }
    drives->push_back(std::move(columns));
  }
  if (driven_classes == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("weight_names: none of the ", o.weight_names.size(),
                     " names drives a shape of model '", model.name(), "'"));
  }
  // The whole rig, as GenerateRig answers it: a frame of weight 1 on one
  // class is that shape, and all-zero weights the rig's neutral, exactly.
  GenerateRigRequest rig;
  rig.face = avatar;
  rig.alpha = o.alpha;
  ASSIGN_OR_RETURN(const std::vector<Positions> shapes, model.GenerateRig(rig));
  const Positions& base = shapes[model.neutral_expression()];
  const int64_t n = base.size();
  *neutral = Eigen::Map<const Eigen::VectorXf>(base.data(), n);
  deltas->resize(n, driven_classes);
  for (size_t k = 0; k < classes.size(); ++k) {
    if (column_of[k] < 0) continue;
    deltas->col(column_of[k]) =
        Eigen::Map<const Eigen::VectorXf>(shapes[k].data(), n) - *neutral;
  }
  return absl::OkStatus();
}

// [1, S] <-> std::vector<float>, for the filter.
std::vector<float> ToVector(const at::Tensor& t) {
  return internal::CodesVector(t)[0];
}

}  // namespace

RetargetSession::RetargetSession(std::unique_ptr<State> state)
    : state_(std::move(state)) {}
RetargetSession::~RetargetSession() = default;

absl::StatusOr<std::unique_ptr<RetargetSession>> RetargetSession::Create(
    std::shared_ptr<const FaceModel> model, const Positions& avatar,
    RetargetOptions options) {
  RETURN_IF_ERROR(CheckOptions(options));
  auto st = std::make_unique<State>();
  st->s = model->state_.get();
  const FaceModelState& s = *st->s;
  RETURN_IF_ERROR(internal::CheckFace(s, avatar, "avatar"));
  if (options.performer_neutral.has_value()) {
    RETURN_IF_ERROR(internal::CheckFace(s, *options.performer_neutral,
                                        "performer_neutral"));
  }
  if (!options.weight_names.empty()) {
    RETURN_IF_ERROR(BuildRig(*model, avatar, options, &st->rig_neutral,
                             &st->rig_deltas, &st->drives, &st->unused_names));
  }
  RETURN_IF_ERROR(internal::Guarded(
      absl::StatusCode::kInternal, "Retarget", [&]() -> absl::Status {
        c10::InferenceMode guard;
        st->x = internal::Normalize(s, {&avatar});
        st->content = s.generator->content(st->x);
        st->own = s.generator->style(st->x);
        st->reference = options.performer_neutral.has_value()
                            ? internal::FaceStyle(s, *options.performer_neutral)
                            : internal::NeutralTensor(s, NeutralFromClass{});
        return absl::OkStatus();
      }));
  st->avatar = avatar;
  if (options.smoothing.has_value()) st->filter.emplace(*options.smoothing);
  st->model = std::move(model);
  st->options = std::move(options);
  return std::unique_ptr<RetargetSession>(new RetargetSession(std::move(st)));
}

absl::Status RetargetSession::CheckIndex(int64_t index) const {
  if (state_->has_last && index <= state_->last_index) {
    return absl::InvalidArgumentError(absl::StrCat(
        "index ", index, " is not after the previous frame's (",
        state_->last_index, "): frames must come in increasing index order"));
  }
  return absl::OkStatus();
}

absl::StatusOr<Positions> RetargetSession::MeshFrame(int64_t index,
                                                     const Positions& face) {
  State& st = *state_;
  const FaceModelState& s = *st.s;
  RETURN_IF_ERROR(CheckIndex(index));
  RETURN_IF_ERROR(internal::CheckFace(s, face, "face"));
  ASSIGN_OR_RETURN(
      Positions out,
      internal::Guarded(
          absl::StatusCode::kInternal, "Retarget",
          [&]() -> absl::StatusOr<Positions> {
            c10::InferenceMode guard;
            at::Tensor target = internal::FaceStyle(s, face);
            if (st.filter.has_value()) {
              target = internal::CodesTensor(
                  {st.filter->Filter(ToVector(target), index / st.options.fps)},
                  s.style_dim);
            }
            const RetargetOptions& o = st.options;
            const bool change = o.performer_neutral.has_value();
            at::Tensor code;
            if (change) {
              code =
                  internal::ChangeCode(st.own, target, st.reference, o.alpha);
            } else if (o.alpha != 1.0f) {
              code = internal::Lerp(st.reference, target,
                                    at::full({1, 1}, o.alpha, at::kFloat))
                         .contiguous();
            } else {
              code = target.contiguous();
            }
            Positions y = std::move(internal::Translate(
                s, {&st.avatar}, st.x, st.content, code, st.own)[0]);
            if (change && o.support_mm > 0) {
              y = KeepSourceSupport(st.avatar, y, face, *o.performer_neutral,
                                    o.support_mm);
            }
            return y;
          }));
  if (!out.allFinite()) {
    return absl::InvalidArgumentError(
        "the result is not finite: the frame's coordinates are too far from "
        "the model's range (float32 overflow)");
  }
  st.has_last = true;
  st.last_index = index;
  return out;
}

absl::StatusOr<Positions> RetargetSession::WeightFrame(
    int64_t index, absl::Span<const float> weights) {
  State& st = *state_;
  RETURN_IF_ERROR(CheckIndex(index));
  if (st.drives.empty()) {
    return absl::InvalidArgumentError(
        "weights: this session has no weight_names (open it with the names "
        "of the weights, e.g. ARKit's)");
  }
  if (weights.size() != st.drives.size()) {
    return absl::InvalidArgumentError(absl::StrCat("weights: ", weights.size(),
                                                   " values; the session's "
                                                   "weight_names has ",
                                                   st.drives.size()));
  }
  for (size_t i = 0; i < weights.size(); ++i) {
    if (!std::isfinite(weights[i])) {
      return absl::InvalidArgumentError(
          absl::StrCat("weights[", i, "] is not finite"));
    }
  }
  std::vector<float> w(weights.begin(), weights.end());
  if (st.filter.has_value()) w = st.filter->Filter(w, index / st.options.fps);
  Eigen::VectorXf c = Eigen::VectorXf::Zero(st.rig_deltas.cols());
  for (size_t i = 0; i < w.size(); ++i) {
    for (const int k : st.drives[i]) c[k] += w[i];
  }
  Eigen::VectorXf y = st.rig_neutral;
  for (int64_t k = 0; k < c.size(); ++k) {
    if (c[k] != 0.0f) y.noalias() += c[k] * st.rig_deltas.col(k);
  }
  st.has_last = true;
  st.last_index = index;
  return Positions(Eigen::Map<const Positions>(y.data(), y.size() / 3, 3));
}

void RetargetSession::ResetSmoothing() {
  if (state_->filter.has_value()) state_->filter->Reset();
}

const FaceModel& RetargetSession::model() const { return *state_->model; }

const std::vector<std::string>& RetargetSession::unused_weight_names() const {
  return state_->unused_names;
}

int64_t RetargetSession::state_bytes() const {
  const State& st = *state_;
  const int64_t floats = st.rig_deltas.size() + st.rig_neutral.size() +
                         3 * st.avatar.size() +
                         (st.options.performer_neutral.has_value()
                              ? st.options.performer_neutral->size()
                              : 0);
  return 4 * floats;
}

}  // namespace facetune
