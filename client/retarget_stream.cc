#include "client/retarget_stream.h"

#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <chrono>
#include <optional>
#include <thread>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace facetune::client {
namespace {

// The position in `frames` of the frame with `index` or the first after it.
size_t PositionOf(const std::vector<v1::RetargetFrame>& frames, int64_t index) {
  return std::lower_bound(frames.begin(), frames.end(), index,
                          [](const v1::RetargetFrame& f, int64_t i) {
                            return f.index() < i;
                          }) -
         frames.begin();
}

std::optional<int64_t> NextFrameTrailer(const grpc::ClientContext& context) {
  const auto& md = context.GetServerTrailingMetadata();
  const auto it = md.find("facetune-next-frame");
  int64_t next = 0;
  if (it == md.end() ||
      !absl::SimpleAtoi(absl::string_view(it->second.data(), it->second.size()),
                        &next)) {
    return std::nullopt;
  }
  return next;
}

}  // namespace

absl::Status RunRetargetStream(
    FaceTuneClient& client, v1::RetargetSession session,
    const std::vector<v1::RetargetFrame>& frames,
    const std::function<absl::Status(const v1::RetargetFrameResult&,
                                     const v1::ModelRef&)>& on_answer,
    RetargetStats* stats) {
  const auto start = std::chrono::steady_clock::now();
  size_t next = 0;  // the first frame not answered
  for (int attempt = 0;; ++attempt) {
    grpc::ClientContext context;
    auto stream = client.OpenRetarget(&context);
    v1::RetargetRequest open;
    *open.mutable_session() = session;
    stream->Write(open);
    // Frames go out on their own thread while answers are read here; the
    // stream's flow control paces the writer.
    const size_t first = next;
    std::thread writer([&stream, &frames, first] {
      v1::RetargetRequest r;
      for (size_t i = first; i < frames.size(); ++i) {
        *r.mutable_frame() = frames[i];
        if (!stream->Write(r)) return;
      }
      stream->WritesDone();
    });
    absl::Status failed;
    v1::RetargetResponse r;
    v1::ModelRef model;
    while (stream->Read(&r)) {
      if (r.has_opened()) {
        model = r.opened().model();
        // Resumed streams keep the version the performance started on.
        *session.mutable_model() = model;
        continue;
      }
      const v1::RetargetFrameResult& frame = r.frame();
      stats->frames_dropped += frame.dropped_size();
      failed = on_answer(frame, model);
      if (!failed.ok()) {
        context.TryCancel();
        break;
      }
      ++stats->frames_answered;
      next = PositionOf(frames, frame.index() + 1);
    }
    writer.join();
    const grpc::Status st = stream->Finish();
    stats->seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
            .count();
    if (!failed.ok()) return failed;
    absl::Status status = FromGrpcStatus(st, "Retarget");
    if (status.ok() || next >= frames.size()) return absl::OkStatus();
    // A server that shuts down cancels the streams that reach it after its
    // drain has ended (CANCELLED, though this client cancelled nothing):
    // resumable like UNAVAILABLE.
    const bool server_cancelled = status.code() == absl::StatusCode::kCancelled;
    if (std::optional<int64_t> n = NextFrameTrailer(context)) {
      next = std::max(next, PositionOf(frames, *n));
    }
    if ((!IsRetryable(status.code()) && !server_cancelled) ||
        attempt >= client.options().retry.retries) {
      return status;
    }
    ++stats->resumes;
    std::this_thread::sleep_for(
        std::chrono::duration<double>(client.RetryBackoffSeconds(attempt)));
  }
}

}  // namespace facetune::client
