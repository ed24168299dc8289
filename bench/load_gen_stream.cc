#include "bench/load_gen_stream.h"

#include <algorithm>
#include <cstdio>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"

namespace facetune::bench {
namespace {

struct StreamResult {
  int64_t sent = 0;      // after the warm-up
  int64_t answered = 0;  // of those
  int64_t dropped = 0;   // of those, listed as skipped
  int64_t reordered = 0;
  std::vector<double> latency_ms;
  double seconds = 0;  // measured window of this stream
  grpc::Status status;
};

v1::RetargetSession Session(const LoadGenOptions& o, const Workload& w) {
  v1::RetargetSession s;
  *s.mutable_model() = w.request.model();
  *s.mutable_avatar() = w.request.contents(0);
  if (w.request.style().has_change()) {
    *s.mutable_performer_neutral() = w.request.style().change().neutral();
  }
  *s.mutable_output() = w.request.output();
  s.set_fps(o.stream_fps > 0 ? static_cast<float>(o.stream_fps) : 60.0f);
  s.set_latest_only(o.latest_only);
  if (o.stream_frames == "weights") {
    for (const std::string& e : w.info.expressions()) {
      if (e != "neutral") s.add_weight_names(e);
    }
  }
  return s;
}

// The frames a stream cycles through.
std::vector<v1::RetargetFrame> Frames(const LoadGenOptions& o,
                                      const Workload& w,
                                      const v1::RetargetSession& s) {
  std::vector<v1::RetargetFrame> frames(8);
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> weight(0.0f, 1.0f);
  const v1::Style& style = w.request.style();
  const v1::Mesh face = style.has_change() ? style.change().face()
                        : style.has_mesh() ? style.mesh()
                                           : w.request.contents(0);
  for (size_t i = 0; i < frames.size(); ++i) {
    if (o.stream_frames == "weights") {
      for (int k = 0; k < s.weight_names_size(); ++k) {
        frames[i].mutable_weights()->add_values(weight(rng));
      }
    } else {
      *frames[i].mutable_face() = i % 2 == 0 ? face : w.request.contents(0);
    }
  }
  return frames;
}

StreamResult RunOneStream(const LoadGenOptions& o, v1::FaceTune::Stub& stub,
                          const Workload& w, double phase_s,
                          Clock::time_point start) {
  StreamResult r;
  grpc::ClientContext context;
  auto stream = stub.Retarget(&context);
  v1::RetargetRequest open;
  *open.mutable_session() = Session(o, w);
  const std::vector<v1::RetargetFrame> frames = Frames(o, w, open.session());
  v1::RetargetResponse answer;
  if (!stream->Write(open) || !stream->Read(&answer) || !answer.has_opened()) {
    r.status = stream->Finish();
    return r;
  }
  const Clock::time_point measured = start + Seconds(o.warmup_s);
  const Clock::time_point end = measured + Seconds(o.duration_s);
  std::mutex mu;
  std::vector<Clock::time_point> sent_at;
  std::thread writer([&] {
    v1::RetargetRequest req;
    for (int64_t k = 0;; ++k) {
      const Clock::time_point due =
          o.stream_fps > 0
              ? start + Seconds(phase_s + static_cast<double>(k) / o.stream_fps)
              : Clock::now();
      if (due >= end) break;
      std::this_thread::sleep_until(due);
      *req.mutable_frame() = frames[k % frames.size()];
      req.mutable_frame()->set_index(k);
      {
        std::lock_guard<std::mutex> lock(mu);
        sent_at.push_back(Clock::now());
      }
      if (!stream->Write(req)) break;
    }
    stream->WritesDone();
  });
  int64_t last = -1;
  while (stream->Read(&answer)) {
    const Clock::time_point now = Clock::now();
    const v1::RetargetFrameResult& f = answer.frame();
    Clock::time_point sent;
    {
      std::lock_guard<std::mutex> lock(mu);
      sent = sent_at[f.index()];
    }
    if (f.index() <= last) ++r.reordered;
    last = std::max(last, f.index());
    if (sent < measured) continue;
    ++r.answered;
    r.latency_ms.push_back(Ms(now - sent));
    for (const int64_t d : f.dropped()) {
      std::lock_guard<std::mutex> lock(mu);
      if (sent_at[d] >= measured) ++r.dropped;
    }
  }
  writer.join();
  r.status = stream->Finish();
  for (const Clock::time_point t : sent_at) r.sent += t >= measured ? 1 : 0;
  r.seconds = o.duration_s;
  return r;
}

}  // namespace

absl::Status RunStreamLevels(const LoadGenOptions& o, v1::FaceTune::Stub& stub,
                             const Workload& w, Json& json) {
  std::printf(
      "\nRetarget streams: %s frames at %s, %s\n"
      "%8s %6s %10s %10s %9s %9s %9s %9s %6s %9s %6s\n",
      o.stream_frames.c_str(),
      o.stream_fps > 0 ? absl::StrCat(o.stream_fps, " fps").c_str()
                       : "full speed",
      o.latest_only ? "latest-only" : "every frame", "streams", "round", "sent",
      "answered", "fps/strm", "p50 ms", "p90 ms", "p99 ms", "lost", "reordered",
      "drop");
  Json levels = Json::array();
  absl::Status failed;
  std::mt19937 rng(1);
  for (int round = 0; round < o.rounds; ++round) {
    for (const int n : o.streams) {
      std::uniform_real_distribution<double> phase(
          0.0, o.stream_fps > 0 ? 1.0 / o.stream_fps : 0.0);
      const Clock::time_point start = Clock::now() + Seconds(0.2);
      std::vector<StreamResult> results(n);
      std::vector<std::thread> threads;
      for (int i = 0; i < n; ++i) {
        const double p = phase(rng);
        threads.emplace_back(
            [&, i, p] { results[i] = RunOneStream(o, stub, w, p, start); });
      }
      for (std::thread& t : threads) t.join();
      StreamResult all;
      for (StreamResult& r : results) {
        all.sent += r.sent;
        all.answered += r.answered;
        all.dropped += r.dropped;
        all.reordered += r.reordered;
        all.latency_ms.insert(all.latency_ms.end(), r.latency_ms.begin(),
                              r.latency_ms.end());
        if (!r.status.ok() && failed.ok()) {
          failed = absl::FailedPreconditionError(
              absl::StrCat("a stream ended with ", r.status.error_code(), ": ",
                           r.status.error_message()));
        }
      }
      const int64_t lost = all.sent - all.answered - all.dropped;
      const Summary s = Summarize(all.latency_ms);
      const double fps = all.answered / (o.duration_s * n);
      std::printf(
          "%8d %6d %10ld %10ld %9.1f %9.2f %9.2f %9.2f %6ld %9ld %6ld\n", n,
          round, all.sent, all.answered, fps, s.p50, s.p90, s.p99, lost,
          all.reordered, all.dropped);
      std::fflush(stdout);
      if ((lost != 0 || all.reordered != 0) && failed.ok()) {
        failed = absl::FailedPreconditionError(
            absl::StrCat(n, " streams: ", lost, " frames lost, ", all.reordered,
                         " reordered"));
      }
      levels.push_back(Json{{"streams", n},
                            {"round", round},
                            {"sent", all.sent},
                            {"answered", all.answered},
                            {"dropped", all.dropped},
                            {"lost", lost},
                            {"reordered", all.reordered},
                            {"fps_per_stream", fps},
                            {"latency", SummaryJson(s)},
                            {"histogram", Histogram(all.latency_ms)}});
    }
  }
  json["streams"] = Json{{"frames", o.stream_frames},
                         {"fps", o.stream_fps},
                         {"latest_only", o.latest_only},
                         {"levels", std::move(levels)}};
  return failed;
}

}  // namespace facetune::bench
