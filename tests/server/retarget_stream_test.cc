// facetune.v1 Retarget over real gRPC (loopback) against the real service
// and the test bundle: frames in order, bit-identical to unary calls, bad
// frames, latest-only, hot reload, drain, and the stream limits.
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "core/mesh/draco_codec.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/server.h"
#include "tests/core/model/test_model.h"
#include "tests/server/server_test_util.h"

namespace facetune::server {
namespace {

using ::facetune::server::testing::StartTestServerOrDie;
using ::facetune::server::testing::TestServer;
using ::facetune::server::testing::TestServerOptions;
using ::facetune::testing::IctTestModel;
using ::testing::HasSubstr;
using Stream =
    grpc::ClientReaderWriter<v1::RetargetRequest, v1::RetargetResponse>;

const std::vector<Positions>& Faces() { return IctTestModel().faces; }

v1::Mesh WireMesh(const Positions& p) {
  Mesh m;
  m.positions = p;
  DracoEncodeOptions o;
  o.method = DracoMethod::kPositionsOnly;
  auto bytes = EncodeDraco(m, o);
  EXPECT_TRUE(bytes.ok()) << bytes.status();
  v1::Mesh out;
  out.set_draco(*bytes);
  return out;
}

Positions Unwire(const v1::Mesh& m) {
  auto p = DecodeDraco(m.draco());
  EXPECT_TRUE(p.ok()) << p.status();
  return p.ok() ? p->positions : Positions();
}

v1::RetargetRequest Session(int64_t version = 3) {
  v1::RetargetRequest r;
  v1::RetargetSession* s = r.mutable_session();
  s->mutable_model()->set_name("ict");
  s->mutable_model()->set_version(version);
  *s->mutable_avatar() = WireMesh(Faces()[1]);
  return r;
}

v1::RetargetRequest MeshFrame(int64_t index, const Positions& face) {
  v1::RetargetRequest r;
  r.mutable_frame()->set_index(index);
  *r.mutable_frame()->mutable_face() = WireMesh(face);
  return r;
}

struct OpenStream {
  std::unique_ptr<grpc::ClientContext> context =
      std::make_unique<grpc::ClientContext>();
  std::unique_ptr<Stream> stream;
  v1::RetargetOpened opened;
};

// Opens a stream with `session` and reads its `opened` answer.
OpenStream Open(v1::FaceTune::Stub& stub, const v1::RetargetRequest& session) {
  OpenStream s;
  s.stream = stub.Retarget(s.context.get());
  EXPECT_TRUE(s.stream->Write(session));
  v1::RetargetResponse r;
  EXPECT_TRUE(s.stream->Read(&r));
  EXPECT_TRUE(r.has_opened());
  s.opened = r.opened();
  return s;
}

std::string Trailer(const grpc::ClientContext& c, const std::string& key) {
  const auto& md = c.GetServerTrailingMetadata();
  const auto it = md.find(key);
  return it == md.end() ? ""
                        : std::string(it->second.data(), it->second.size());
}

class RetargetStreamTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { h_ = new TestServer(StartTestServerOrDie()); }
  static void TearDownTestSuite() {
    delete h_;
    h_ = nullptr;
  }
  static v1::FaceTune::Stub& stub() { return *h_->stub; }
  static TestServer* h_;
};
TestServer* RetargetStreamTest::h_ = nullptr;

TEST_F(RetargetStreamTest, MeshFramesAnswerInOrderBitIdenticalToTransfer) {
  for (const bool with_neutral : {false, true}) {
    v1::RetargetRequest session = Session();
    if (with_neutral) {
      *session.mutable_session()->mutable_performer_neutral() =
          WireMesh(Faces()[6]);
    }
    OpenStream s = Open(stub(), session);
    EXPECT_EQ(s.opened.model().version(), 3);
    for (int f = 2; f < 6; ++f) {
      ASSERT_TRUE(s.stream->Write(MeshFrame(10 * f, Faces()[f])));
    }
    s.stream->WritesDone();
    for (int f = 2; f < 6; ++f) {
      v1::RetargetResponse r;
      ASSERT_TRUE(s.stream->Read(&r));
      ASSERT_TRUE(r.has_frame());
      EXPECT_EQ(r.frame().index(), 10 * f);
      // The same frame as a unary Transfer: the same Draco bytes.
      v1::TransferRequest t;
      t.mutable_model()->set_name("ict");
      t.mutable_model()->set_version(3);
      *t.add_contents() = WireMesh(Faces()[1]);
      if (with_neutral) {
        *t.mutable_style()->mutable_change()->mutable_face() =
            WireMesh(Faces()[f]);
        *t.mutable_style()->mutable_change()->mutable_neutral() =
            WireMesh(Faces()[6]);
      } else {
        *t.mutable_style()->mutable_mesh() = WireMesh(Faces()[f]);
      }
      grpc::ClientContext c;
      v1::TransferResponse unary;
      ASSERT_TRUE(stub().Transfer(&c, t, &unary).ok());
      EXPECT_EQ(r.frame().mesh().draco(), unary.meshes(0).draco())
          << "frame " << f << ", neutral " << with_neutral;
    }
    v1::RetargetResponse extra;
    EXPECT_FALSE(s.stream->Read(&extra));
    EXPECT_TRUE(s.stream->Finish().ok());
  }
}

TEST_F(RetargetStreamTest, WeightFramesBlendTheAvatarsRig) {
  v1::RetargetRequest session = Session();
  session.mutable_session()->add_weight_names("smile");
  session.mutable_session()->add_weight_names("jaw_open");
  session.mutable_session()->add_weight_names("tongueOut");
  OpenStream s = Open(stub(), session);
  EXPECT_THAT(s.opened.unused_weight_names(),
              ::testing::ElementsAre("tongueOut"));
  v1::GenerateRigRequest g;
  g.mutable_model()->set_name("ict");
  *g.mutable_face() = WireMesh(Faces()[1]);
  g.mutable_output()->set_position_bits(0);
  grpc::ClientContext c;
  v1::GenerateRigResponse rig;
  ASSERT_TRUE(stub().GenerateRig(&c, g, &rig).ok());
  const Positions neutral = Unwire(rig.shapes(0).mesh());
  const Positions smile = Unwire(rig.shapes(1).mesh());
  v1::RetargetRequest frame;
  frame.mutable_frame()->set_index(0);
  for (const float w : {1.0f, 0.0f, 0.7f}) {
    frame.mutable_frame()->mutable_weights()->add_values(w);
  }
  ASSERT_TRUE(s.stream->Write(frame));
  v1::RetargetResponse r;
  ASSERT_TRUE(s.stream->Read(&r));
  // Output quantized at 15 bits (~0.005 mm).
  EXPECT_LE((Unwire(r.frame().mesh()) - smile).cwiseAbs().maxCoeff(), 0.01);
  EXPECT_GT((smile - neutral).cwiseAbs().maxCoeff(), 0.05);
  s.stream->WritesDone();
  EXPECT_TRUE(s.stream->Finish().ok());
}

TEST_F(RetargetStreamTest, ABadFrameEndsTheStreamNamingItsIndex) {
  OpenStream s = Open(stub(), Session());
  ASSERT_TRUE(s.stream->Write(MeshFrame(1, Faces()[2])));
  v1::RetargetRequest bad = MeshFrame(2, Faces()[3]);
  bad.mutable_frame()->mutable_face()->set_draco("not draco");
  ASSERT_TRUE(s.stream->Write(bad));
  v1::RetargetResponse r;
  ASSERT_TRUE(s.stream->Read(&r));
  EXPECT_EQ(r.frame().index(), 1);
  while (s.stream->Read(&r)) {
  }
  const grpc::Status st = s.stream->Finish();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("frame 2: face: "));
  EXPECT_EQ(Trailer(*s.context, "facetune-frame-index"), "2");

  // Out of order, a second session, a frame first, an unknown model.
  OpenStream o = Open(stub(), Session());
  ASSERT_TRUE(o.stream->Write(MeshFrame(5, Faces()[2])));
  ASSERT_TRUE(o.stream->Write(MeshFrame(4, Faces()[2])));
  while (o.stream->Read(&r)) {
  }
  EXPECT_THAT(o.stream->Finish().error_message(),
              HasSubstr("frame 4: index 4 is not after the previous frame's"));
  for (const bool frame_first : {true, false}) {
    grpc::ClientContext c;
    auto stream = stub().Retarget(&c);
    if (frame_first) {
      stream->Write(MeshFrame(0, Faces()[2]));
    } else {
      v1::RetargetRequest unknown = Session();
      unknown.mutable_session()->mutable_model()->set_name("nope");
      stream->Write(unknown);
    }
    while (stream->Read(&r)) {
    }
    const grpc::Status st2 = stream->Finish();
    EXPECT_EQ(st2.error_code(), frame_first ? grpc::StatusCode::INVALID_ARGUMENT
                                            : grpc::StatusCode::NOT_FOUND)
        << st2.error_message();
  }
}

TEST_F(RetargetStreamTest, LatestOnlySkipsStaleFramesAndSaysSo) {
  v1::RetargetRequest session = Session();
  session.mutable_session()->set_latest_only(true);
  OpenStream s = Open(stub(), session);
  constexpr int kFrames = 40;
  for (int f = 0; f < kFrames; ++f) {
    ASSERT_TRUE(s.stream->Write(MeshFrame(f, Faces()[2 + f % 4])));
  }
  s.stream->WritesDone();
  std::vector<int> seen(kFrames, 0);
  int64_t last = -1;
  int answered = 0;
  v1::RetargetResponse r;
  while (s.stream->Read(&r)) {
    ASSERT_TRUE(r.has_frame());
    for (const int64_t d : r.frame().dropped()) {
      EXPECT_GT(d, last);
      EXPECT_LT(d, r.frame().index());
      ++seen[d];
    }
    EXPECT_GT(r.frame().index(), last);
    last = r.frame().index();
    ++seen[last];
    ++answered;
  }
  EXPECT_TRUE(s.stream->Finish().ok());
  EXPECT_EQ(last, kFrames - 1);  // the newest frame is always answered
  for (int f = 0; f < kFrames; ++f) EXPECT_EQ(seen[f], 1) << "frame " << f;
  // A client that writes faster than frames compute gets some skipped.
  EXPECT_LT(answered, kFrames);
}

TEST_F(RetargetStreamTest, IdleStreamsHoldNoSlotAndOpenStreamsAreLimited) {
  FaceTuneServiceOptions service;
  service.max_inflight = 1;
  service.max_streams = 2;
  TestServerOptions o;
  o.server.service = service;
  TestServer h = StartTestServerOrDie(o);
  OpenStream a = Open(*h.stub, Session());
  OpenStream b = Open(*h.stub, Session());
  // Two idle streams; the one in-flight slot still serves a unary call.
  v1::NeutralizeRequest n;
  n.mutable_model()->set_name("ict");
  *n.add_meshes() = WireMesh(Faces()[2]);
  grpc::ClientContext c;
  v1::NeutralizeResponse out;
  EXPECT_TRUE(h.stub->Neutralize(&c, n, &out).ok());
  grpc::ClientContext third_context;
  auto third = h.stub->Retarget(&third_context);
  third->Write(Session());
  v1::RetargetResponse r;
  EXPECT_FALSE(third->Read(&r));
  const grpc::Status st = third->Finish();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(st.error_message(), HasSubstr("open-stream limit (2"));
  for (OpenStream* s : {&a, &b}) {
    ASSERT_TRUE(s->stream->Write(MeshFrame(0, Faces()[3])));
    ASSERT_TRUE(s->stream->Read(&r));
    s->stream->WritesDone();
    EXPECT_TRUE(s->stream->Finish().ok());
  }
}

TEST(RetargetStreamReloadTest, AStreamKeepsItsVersionAcrossReloadsAndDrains) {
  TestServer h = StartTestServerOrDie();
  OpenStream s = Open(*h.stub, Session(/*version=*/0));
  EXPECT_EQ(s.opened.model().version(), 3);
  v1::RetargetResponse r;
  ASSERT_TRUE(s.stream->Write(MeshFrame(0, Faces()[2])));
  ASSERT_TRUE(s.stream->Read(&r));
  const std::string before = r.frame().mesh().draco();
  // Version 3 leaves the repository and version 7 arrives.
  h.dir.AddModel("ict", 7);
  std::filesystem::remove_all(h.dir.root() + "/ict/3");
  ASSERT_TRUE(h.repo->Reload().ok());
  ASSERT_FALSE(h.repo->Get("ict", 3).ok());
  ASSERT_TRUE(s.stream->Write(MeshFrame(1, Faces()[2])));
  ASSERT_TRUE(s.stream->Read(&r));
  EXPECT_EQ(r.frame().mesh().draco(), before);  // still version 3's session
  // Drain: the stream ends UNAVAILABLE, telling where to resume.
  h.server->service().StartDraining();
  EXPECT_FALSE(s.stream->Read(&r));
  const grpc::Status st = s.stream->Finish();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_THAT(st.error_message(), HasSubstr("resume from frame 2"));
  EXPECT_EQ(Trailer(*s.context, "facetune-next-frame"), "2");
  // The server forgets the stream once gRPC is done with it (OnDone), a
  // moment after the client has its status.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (h.server->service().open_streams() > 0 &&
         std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_EQ(h.server->service().open_streams(), 0);
}

}  // namespace
}  // namespace facetune::server
