// RetargetStream: the server side of one facetune.v1 Retarget stream, a
// gRPC callback bidi reactor over FaceTuneService's worker pool.
//
// Life of a stream: admitted when it opens (token, drain, --max-streams);
// the first message (the session) is parsed and RetargetSession::Create()d
// on a worker, which answers `opened`; then every frame read is queued and
// computed on a worker, one at a time and in order, each holding one of the
// service's in-flight slots only while it computes (idle streams hold
// none), and answered before the next is computed. At most
// kMaxQueuedFrames frames wait: beyond them the stream stops reading, so
// HTTP/2 flow control slows the client (backpressure); with latest_only it
// keeps reading and skips all but the newest waiting frame.
//
// Ends: OK when the client half-closes and every frame is answered; a bad
// message or frame ends it with INVALID_ARGUMENT ("frame <index>: ...",
// trailing metadata facetune-frame-index); Drain() (SIGTERM) answers the
// frames already received, then UNAVAILABLE with facetune-next-frame.
//
// Ownership: the stream owns itself through a shared_ptr that OnDone()
// releases; worker tasks hold a reference while they run, and the service
// keeps a weak one to drain it.
#ifndef FACETUNE_SERVER_RETARGET_STREAM_H_
#define FACETUNE_SERVER_RETARGET_STREAM_H_

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "absl/status/status.h"
#include "core/mesh/draco_codec.h"
#include "core/model/retarget_session.h"
#include "facetune/v1/facetune.pb.h"
#include "server/memory_budget.h"
#include "server/model_repository.h"

namespace facetune::server {

class FaceTuneService;

class RetargetStream final
    : public grpc::ServerBidiReactor<v1::RetargetRequest, v1::RetargetResponse>,
      public std::enable_shared_from_this<RetargetStream> {
 public:
  // Frames received and not yet being computed, at most.
  static constexpr int kMaxQueuedFrames = 4;

  // Starts a stream on `context`; `rejected` not OK finishes it at once
  // with that status. The returned reactor is gRPC's until OnDone().
  static grpc::ServerBidiReactor<v1::RetargetRequest, v1::RetargetResponse>*
  Start(FaceTuneService* service, grpc::CallbackServerContext* context,
        absl::Status rejected);

  // Stops reading; answers the frames received, then finishes UNAVAILABLE.
  void Drain();

  void OnReadDone(bool ok) override;
  void OnWriteDone(bool ok) override;
  void OnDone() override;

 private:
  RetargetStream(FaceTuneService* service,
                 grpc::CallbackServerContext* context);

  // All below with mu_ held.
  void ReadNext();
  void MaybeCompute();
  void MaybeFinish();
  void Fail(absl::Status status, std::optional<int64_t> frame_index);
  void FinishOnce(const absl::Status& status);
  int64_t NextFrameIndex() const;

  // On a worker, without mu_.
  void Open(const v1::RetargetSession& session);
  absl::Status ComputeFrame(const v1::RetargetFrame& frame,
                            v1::RetargetFrameResult* out);
  void Answer(absl::Status status, int64_t index);

  FaceTuneService* const service_;
  grpc::CallbackServerContext* const context_;
  const std::chrono::steady_clock::time_point start_;
  std::shared_ptr<RetargetStream> self_;  // released by OnDone()

  std::mutex mu_;
  v1::RetargetRequest in_;
  v1::RetargetResponse out_;
  bool opened_ = false;       // the session is parsed and answered
  bool reading_ = false;      // a read is outstanding
  bool read_paused_ = false;  // the queue was full
  bool client_done_ = false;  // the client half-closed (or left)
  bool busy_ = false;         // a worker is opening or computing
  bool writing_ = false;
  bool draining_ = false;
  bool finished_ = false;
  std::optional<absl::Status> failure_;
  // Frames received, each holding its bytes of the memory budget.
  struct Queued {
    v1::RetargetFrame frame;
    MemoryBudget::Reservation memory;
  };
  std::deque<Queued> queue_;
  std::vector<int64_t> dropped_;  // latest_only: skipped, not yet reported
  std::optional<int64_t> last_answered_;

  // Set once by Open(); read by the worker that computes a frame.
  std::shared_ptr<const LoadedModel> model_;
  std::unique_ptr<RetargetSession> session_;
  DracoEncodeOptions output_;
  bool latest_only_ = false;
  MemoryBudget::Reservation state_memory_;
  int64_t frames_answered_ = 0;
};

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_RETARGET_STREAM_H_
