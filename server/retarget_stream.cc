#include "server/retarget_stream.h"

#include <glog/logging.h>

#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/util/status_macros.h"
#include "server/facetune_service.h"
#include "server/retarget_wire.h"
#include "server/wire.h"

namespace facetune::server {
namespace {

constexpr char kFrameRpc[] = "RetargetFrame";
constexpr char kStreamRpc[] = "Retarget";

absl::Status Prefixed(const absl::Status& s, absl::string_view prefix) {
  return absl::Status(s.code(), absl::StrCat(prefix, s.message()));
}

}  // namespace

grpc::ServerBidiReactor<v1::RetargetRequest, v1::RetargetResponse>*
RetargetStream::Start(FaceTuneService* service,
                      grpc::CallbackServerContext* context,
                      absl::Status rejected) {
  std::shared_ptr<RetargetStream> s(new RetargetStream(service, context));
  s->self_ = s;
  std::lock_guard<std::mutex> lock(s->mu_);
  if (!rejected.ok()) {
    s->FinishOnce(rejected);
  } else {
    service->RegisterStream(s);
    s->ReadNext();
  }
  return s.get();
}

RetargetStream::RetargetStream(FaceTuneService* service,
                               grpc::CallbackServerContext* context)
    : service_(service),
      context_(context),
      start_(std::chrono::steady_clock::now()) {}

void RetargetStream::ReadNext() {
  if (reading_ || client_done_ || draining_ || finished_ || failure_) return;
  reading_ = true;
  read_paused_ = false;
  StartRead(&in_);
}

void RetargetStream::OnReadDone(bool ok) {
  std::lock_guard<std::mutex> lock(mu_);
  reading_ = false;
  if (!ok) {
    client_done_ = true;
    MaybeFinish();
    return;
  }
  // A frame read after the drain began is not answered: the client
  // resumes from it (NextFrameIndex()).
  if (draining_ || finished_ || failure_) return;
  if (!opened_) {
    if (!in_.has_session()) {
      Fail(absl::InvalidArgumentError(
               "the stream's first message must be a session "
               "(RetargetRequest.session)"),
           std::nullopt);
      return;
    }
    busy_ = true;
    auto self = shared_from_this();
    service_->pool_.Submit([self, session = std::move(*in_.mutable_session())] {
      self->Open(session);
    });
    return;  // the next read starts once the session is answered
  }
  if (!in_.has_frame()) {
    Fail(absl::InvalidArgumentError(
             "after the session every message must be a frame "
             "(RetargetRequest.frame)"),
         std::nullopt);
    return;
  }
  absl::StatusOr<MemoryBudget::Reservation> memory = service_->budget_.Reserve(
      static_cast<int64_t>(in_.ByteSizeLong()), "a received frame");
  if (!memory.ok()) {
    Fail(Prefixed(memory.status(),
                  absl::StrCat("frame ", in_.frame().index(), ": ")),
         in_.frame().index());
    return;
  }
  queue_.push_back(Queued{std::move(*in_.mutable_frame()), *std::move(memory)});
  if (latest_only_) {
    while (queue_.size() > 1) {
      dropped_.push_back(queue_.front().frame.index());
      queue_.pop_front();
    }
  }
  if (latest_only_ || static_cast<int>(queue_.size()) < kMaxQueuedFrames) {
    ReadNext();
  } else {
    read_paused_ = true;
  }
  MaybeCompute();
}

void RetargetStream::Open(const v1::RetargetSession& session) {
  CallContext call{service_->telemetry_, kStreamRpc,
                   service_->options_.max_mesh_bytes};
  call.budget = &service_->budget_;
  absl::Status status = [&]() -> absl::Status {
    ASSIGN_OR_RETURN(model_,
                     FindModel(*service_->repository_, session.model()));
    ASSIGN_OR_RETURN(ParsedRetargetSession p,
                     ParseRetargetSession(*model_, session, call));
    // The rig (weight frames) decodes every class once.
    const int64_t faces =
        p.options.weight_names.empty()
            ? 3
            : static_cast<int64_t>(model_->model->expressions().size());
    RETURN_IF_ERROR(ReserveWorkingMemory(*model_, faces, call));
    const bool slot = service_->TakeSlot();
    if (!slot) return service_->InflightLimitError();
    absl::StatusOr<std::unique_ptr<RetargetSession>> created =
        TimedModelCall(call, [&] {
          return RetargetSession::Create(model_->model, p.avatar,
                                         std::move(p.options));
        });
    service_->GiveSlot();
    if (!created.ok()) return Prefixed(created.status(), "session.");
    session_ = *std::move(created);
    ASSIGN_OR_RETURN(state_memory_,
                     service_->budget_.Reserve(session_->state_bytes(),
                                               "the stream's session"));
    output_ = p.output;
    latest_only_ = p.latest_only;
    return absl::OkStatus();
  }();
  std::lock_guard<std::mutex> lock(mu_);
  busy_ = false;
  if (!status.ok()) {
    Fail(status, std::nullopt);
    return;
  }
  opened_ = true;
  out_.Clear();
  v1::RetargetOpened* opened = out_.mutable_opened();
  SetRef(*model_, opened->mutable_model());
  for (const std::string& n : session_->unused_weight_names()) {
    opened->add_unused_weight_names(n);
  }
  if (finished_) return;
  writing_ = true;
  StartWrite(&out_);
}

void RetargetStream::MaybeCompute() {
  if (!opened_ || busy_ || writing_ || queue_.empty() || finished_ ||
      failure_) {
    return;
  }
  busy_ = true;
  auto queued = std::make_shared<Queued>(std::move(queue_.front()));
  queue_.pop_front();
  // The frames skipped before this one (later ones go with a later frame).
  std::vector<int64_t> dropped = std::move(dropped_);
  dropped_.clear();
  if (read_paused_) ReadNext();
  auto self = shared_from_this();
  service_->pool_.Submit([self, queued, dropped = std::move(dropped)] {
    const v1::RetargetFrame& frame = queued->frame;
    const auto start = std::chrono::steady_clock::now();
    v1::RetargetFrameResult result;
    absl::Status status = self->ComputeFrame(frame, &result);
    self->service_->telemetry_->CallFinished(
        kFrameRpc, status.code(), SecondsSince(start), frame.ByteSizeLong(),
        result.mesh().draco().size());
    std::lock_guard<std::mutex> lock(self->mu_);
    self->busy_ = false;
    if (!status.ok()) {
      self->Fail(Prefixed(status, absl::StrCat("frame ", frame.index(), ": ")),
                 frame.index());
      return;
    }
    if (self->finished_) return;
    self->out_.Clear();
    *self->out_.mutable_frame() = std::move(result);
    for (const int64_t d : dropped) self->out_.mutable_frame()->add_dropped(d);
    self->last_answered_ = frame.index();
    self->writing_ = true;
    self->StartWrite(&self->out_);
  });
}

absl::Status RetargetStream::ComputeFrame(const v1::RetargetFrame& frame,
                                          v1::RetargetFrameResult* out) {
  CallContext call{service_->telemetry_, kFrameRpc,
                   service_->options_.max_mesh_bytes};
  call.budget = &service_->budget_;
  if (context_->IsCancelled()) {
    return absl::CancelledError("the client cancelled the stream");
  }
  const LoadedModel& m = *model_;
  std::optional<Positions> face;
  if (frame.has_face()) {
    ASSIGN_OR_RETURN(face, DecodeMesh(m, frame.face(), "face", call));
  } else if (!frame.has_weights()) {
    return absl::InvalidArgumentError("set face or weights");
  }
  RETURN_IF_ERROR(ReserveWorkingMemory(m, 1, call));
  if (!service_->TakeSlot()) return service_->InflightLimitError();
  absl::StatusOr<Positions> y = TimedModelCall(call, [&] {
    if (face.has_value()) return session_->MeshFrame(frame.index(), *face);
    const auto& w = frame.weights().values();
    return session_->WeightFrame(frame.index(),
                                 absl::MakeConstSpan(w.data(), w.size()));
  });
  service_->GiveSlot();
  RETURN_IF_ERROR(y.status());
  out->set_index(frame.index());
  google::protobuf::RepeatedPtrField<v1::Mesh> meshes;
  RETURN_IF_ERROR(EncodeMeshes(m, {*std::move(y)}, output_, &meshes, call));
  *out->mutable_mesh() = std::move(meshes[0]);
  return absl::OkStatus();
}

void RetargetStream::OnWriteDone(bool ok) {
  std::lock_guard<std::mutex> lock(mu_);
  writing_ = false;
  if (!ok) {
    // The client is gone; the call ends with whatever gRPC reports.
    client_done_ = true;
    queue_.clear();
    FinishOnce(absl::CancelledError("the client went away"));
    return;
  }
  if (out_.has_frame()) ++frames_answered_;
  if (out_.has_opened()) ReadNext();
  MaybeCompute();
  MaybeFinish();
}

void RetargetStream::Drain() {
  std::lock_guard<std::mutex> lock(mu_);
  draining_ = true;
  MaybeFinish();
}

int64_t RetargetStream::NextFrameIndex() const {
  if (!queue_.empty()) return queue_.front().frame.index();
  return last_answered_.has_value() ? *last_answered_ + 1 : 0;
}

void RetargetStream::MaybeFinish() {
  if (finished_ || busy_ || writing_) return;
  if (failure_.has_value()) {
    FinishOnce(*failure_);
    return;
  }
  if (draining_ && queue_.empty()) {
    const int64_t next = NextFrameIndex();
    context_->AddTrailingMetadata("facetune-next-frame", std::to_string(next));
    FinishOnce(absl::UnavailableError(absl::StrCat(
        "the server is draining (shutting down); resume from frame ", next,
        " on another replica (smoothing restarts there)")));
    return;
  }
  if (client_done_ && queue_.empty()) FinishOnce(absl::OkStatus());
}

void RetargetStream::Fail(absl::Status status,
                          std::optional<int64_t> frame_index) {
  if (failure_.has_value()) return;
  if (frame_index.has_value()) {
    context_->AddTrailingMetadata("facetune-frame-index",
                                  std::to_string(*frame_index));
  }
  failure_ = std::move(status);
  queue_.clear();
  MaybeFinish();
}

void RetargetStream::FinishOnce(const absl::Status& status) {
  if (finished_) return;
  finished_ = true;
  if (status.code() == absl::StatusCode::kInternal) {
    LOG(ERROR) << "internal error in a Retarget stream: " << status;
  }
  service_->telemetry_->CallFinished(kStreamRpc, status.code(),
                                     SecondsSince(start_), 0, 0);
  Finish(ToGrpcStatus(status));
}

void RetargetStream::OnDone() {
  service_->UnregisterStream(this);
  std::shared_ptr<RetargetStream> self;
  {
    std::lock_guard<std::mutex> lock(mu_);
    self = std::move(self_);
  }
  // `self` may be the last reference: the stream is destroyed here, unless
  // a worker task still holds it (it then checks finished_ and returns).
}

}  // namespace facetune::server
