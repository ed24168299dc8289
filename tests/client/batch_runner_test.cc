// The batch runner (client/batch.h) against the real server library on
// loopback: a jobs file with a failing job, --skip-existing, directory and
// glob inputs, retries counted, the progress lines and bar, and the jobs
// rejected before any call.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include "client/batch.h"
#include "client/commands.h"
#include "client/rpc_client.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/client/client_test_fixture.h"

namespace facetune::client {
namespace {

namespace fs = std::filesystem;
using ::facetune::client::testing::ClientTest;
using ::facetune::client::testing::Connect;
using ::facetune::client::testing::Faces;
using ::facetune::client::testing::kRawMm;
using ::facetune::client::testing::kWireMm;
using ::facetune::client::testing::MaxDiff;
using ::facetune::client::testing::Proxy;
using ::facetune::client::testing::ReadBack;
using ::testing::HasSubstr;

TEST_F(ClientTest, BatchJobsFileWithAFailingJob) {
  WriteFace(1, "a.obj");
  WriteFace(2, "b.obj");
  WriteFace(3, "c.obj");
  std::ofstream(Path("jobs.csv")) << "input,output,expression,alpha\n"
                                  << "# comment\n"
                                  << "a.obj,out/a.ply,smile,\n"
                                  << "b.obj,out/b.obj,no_such_class,\n"
                                  << "\n"
                                  << "c.obj,\"out/sub dir/c.drc\",,0.5\n";
  FaceTuneClient client = MakeClient();
  BatchOptions o;
  o.jobs_file = Path("jobs.csv");
  o.defaults.expression = "jaw_open";
  o.concurrency = 2;
  o.output_options.position_bits = 0;
  std::ostringstream progress;
  auto summary = RunBatch(client, o, progress);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->total, 3);
  EXPECT_EQ(summary->ok, 2);
  EXPECT_EQ(summary->failed, 1);
  EXPECT_EQ(summary->skipped, 0);
  ASSERT_EQ(summary->failures.size(), 1u);
  EXPECT_EQ(summary->failures[0].origin, Path("jobs.csv") + ":4");
  EXPECT_EQ(summary->failures[0].status.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(summary->failures[0].status.message(),
              HasSubstr("no_such_class"));

  auto smile = model().Transfer({{Faces()[1]}, StyleFromClass{"smile"}});
  auto jaw = model().Transfer({{Faces()[3]}, StyleFromClass{"jaw_open"}, 0.5f});
  ASSERT_TRUE(smile.ok() && jaw.ok());
  EXPECT_LT(MaxDiff(ReadBack(Path("out/a.ply")).positions, smile->faces[0]),
            kRawMm);
  EXPECT_LT(
      MaxDiff(ReadBack(Path("out/sub dir/c.drc")).positions, jaw->faces[0]),
      kWireMm);
  EXPECT_FALSE(fs::exists(Path("out/b.obj")));

  // Plain progress lines, one per job.
  EXPECT_THAT(progress.str(), HasSubstr("[3/3]"));
  EXPECT_THAT(progress.str(), HasSubstr("FAILED " + Path("jobs.csv") + ":4"));
  std::ostringstream printed;
  PrintBatchSummary(*summary, printed);
  EXPECT_THAT(printed.str(),
              HasSubstr("batch transfer: 3 jobs: 2 ok, 1 failed, 0 skipped"));
  EXPECT_THAT(printed.str(), HasSubstr("FAILED " + Path("jobs.csv") + ":4 (" +
                                       Path("b.obj") + "): NOT_FOUND"));
}

TEST_F(ClientTest, BatchSkipExistingResumes) {
  WriteFace(1, "a.obj");
  WriteFace(2, "b.obj");
  std::ofstream(Path("jobs.jsonl"))
      << R"({"input": "a.obj", "output": "out/a.obj"})"
      << "\n"
      << R"({"input": "b.obj", "output": "out/b.obj", "neutral_face": "a.obj"})"
      << "\n";
  FaceTuneClient client = MakeClient();
  BatchOptions o;
  o.rpc = BatchRpc::kNeutralize;
  o.jobs_file = Path("jobs.jsonl");
  o.progress = ProgressStyle::kNone;
  auto first = RunBatch(client, o, std::cerr);
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_EQ(first->ok, 2);
  const auto mtime = fs::last_write_time(Path("out/a.obj"));

  // Everything done: nothing is called or rewritten.
  o.skip_existing = true;
  fs::remove(Path("out/b.obj"));
  std::ostringstream lines;
  o.progress = ProgressStyle::kLines;
  auto second = RunBatch(client, o, lines);
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_EQ(second->skipped, 1);
  EXPECT_EQ(second->ok, 1);
  EXPECT_EQ(fs::last_write_time(Path("out/a.obj")), mtime);
  EXPECT_TRUE(fs::exists(Path("out/b.obj")));
  EXPECT_THAT(lines.str(), HasSubstr("skipped " + Path("a.obj")));

  auto third = RunBatch(client, o, lines);
  ASSERT_TRUE(third.ok());
  EXPECT_EQ(third->skipped, 2);
  EXPECT_EQ(third->ok, 0);

  // Without the flag they run again.
  o.skip_existing = false;
  auto fourth = RunBatch(client, o, lines);
  ASSERT_TRUE(fourth.ok());
  EXPECT_EQ(fourth->ok, 2);
}

TEST_F(ClientTest, BatchInputsDirectoryAndGlob) {
  fs::create_directories(Path("in"));
  WriteFace(1, "in/a.obj");
  WriteFace(2, "in/b.ply");
  std::ofstream(Path("in/notes.txt")) << "not a mesh";
  FaceTuneClient client = MakeClient();

  BatchOptions rig;
  rig.rpc = BatchRpc::kRig;
  rig.inputs = Path("in");
  rig.output_dir = Path("rigs");
  rig.defaults.expressions = {"smile", "jaw_open"};
  rig.progress = ProgressStyle::kNone;
  auto r = RunBatch(client, rig, std::cerr);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->ok, 2);
  EXPECT_EQ(r->failed, 0);
  EXPECT_TRUE(fs::exists(Path("rigs/a/rig.json")));
  EXPECT_TRUE(fs::exists(Path("rigs/b/jaw_open.obj")));
  EXPECT_FALSE(fs::exists(Path("rigs/b/neutral.obj")));
  // Resume: the rig.json marks a rig done.
  rig.skip_existing = true;
  fs::remove(Path("rigs/b/rig.json"));
  r = RunBatch(client, rig, std::cerr);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->skipped, 1);
  EXPECT_EQ(r->ok, 1);

  BatchOptions enc;
  enc.rpc = BatchRpc::kEncode;
  enc.inputs = Path("in") + "/*.obj";
  enc.output_dir = Path("codes");
  enc.progress = ProgressStyle::kNone;
  r = RunBatch(client, enc, std::cerr);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->total, 1);
  auto codes = ReadCodesFile(Path("codes/a.json"));
  ASSERT_TRUE(codes.ok()) << codes.status();
  EXPECT_EQ(codes->codes[0].style_size(), model().style_dim());

  BatchOptions tr;
  tr.inputs = Path("in");
  tr.output_dir = Path("drc");
  tr.format = "drc";
  tr.defaults.style_mesh = Path("in/a.obj");
  tr.progress = ProgressStyle::kNone;
  r = RunBatch(client, tr, std::cerr);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->ok, 2);
  EXPECT_EQ(ReadBack(Path("drc/b.drc")).num_vertices(), 6706);

  tr.inputs = Path("in") + "/*.nothing";
  EXPECT_EQ(RunBatch(client, tr, std::cerr).status().code(),
            absl::StatusCode::kNotFound);
}

TEST_F(ClientTest, BatchRetriesAndCountsThem) {
  WriteFace(1, "a.obj");
  WriteFace(2, "b.obj");
  WriteFace(3, "c.obj");
  Proxy proxy(backend_->target, /*failures=*/3);
  auto stub = v1::FaceTune::NewStub(Connect(proxy.target));
  ClientOptions co = Raw();
  co.retry.retries = 4;
  co.retry.initial_backoff_seconds = 0.01;
  FaceTuneClient client(stub.get(), co);
  BatchOptions o;
  o.inputs = tmp_.string();
  o.output_dir = Path("out");
  o.defaults.expression = "smile";
  o.concurrency = 3;
  o.progress = ProgressStyle::kBar;
  std::ostringstream bar;
  auto r = RunBatch(client, o, bar);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->ok, 3);
  EXPECT_EQ(r->failed, 0);
  EXPECT_EQ(r->retries, 3);
  EXPECT_THAT(bar.str(), HasSubstr("\r\033[K["));
  EXPECT_THAT(bar.str(), HasSubstr("3/3  ok 3  failed 0  skipped 0"));
  EXPECT_THAT(bar.str(), HasSubstr("ETA 0:00"));
}

TEST_F(ClientTest, BatchTransfersAChangeWithTheStylesNeutral) {
  WriteFace(1, "a.obj");
  WriteFace(4, "s.obj");
  WriteFace(6, "s_rest.obj");
  std::ofstream(Path("change.jsonl"))
      << R"({"input": "a.obj", "output": "out.obj", "style_mesh": "s.obj", )"
      << R"("style_neutral": "s_rest.obj"})"
      << "\n";
  FaceTuneClient client = MakeClient();
  BatchOptions o;
  o.jobs_file = Path("change.jsonl");
  o.progress = ProgressStyle::kNone;
  o.output_options.position_bits = 0;
  auto summary = RunBatch(client, o, std::cerr);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->ok, 1);
  auto want =
      model().Transfer({{Faces()[1]}, StyleFromChange{Faces()[4], Faces()[6]}});
  ASSERT_TRUE(want.ok());
  EXPECT_LT(MaxDiff(ReadBack(Path("out.obj")).positions, want->faces[0]),
            kRawMm);
}

TEST_F(ClientTest, BatchRejectsBadJobsBeforeCallingAnything) {
  WriteFace(1, "a.obj");
  Proxy proxy(backend_->target, 0);
  auto stub = v1::FaceTune::NewStub(Connect(proxy.target));
  FaceTuneClient client(stub.get(), Raw());
  BatchOptions o;
  o.progress = ProgressStyle::kNone;

  std::ofstream(Path("dup.csv")) << "input,output,expression\n"
                                 << "a.obj,x.obj,smile\n"
                                 << "a.obj,./x.obj,smile\n";
  o.jobs_file = Path("dup.csv");
  auto r = RunBatch(client, o, std::cerr);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("also the output of"));

  std::ofstream(Path("lonely.csv")) << "input,output,expression,style_neutral\n"
                                    << "a.obj,w.obj,smile,a.obj\n";
  o.jobs_file = Path("lonely.csv");
  r = RunBatch(client, o, std::cerr);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("style_neutral"));

  std::ofstream(Path("nostyle.csv")) << "input,output\na.obj,y.obj\n";
  o.jobs_file = Path("nostyle.csv");
  r = RunBatch(client, o, std::cerr);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("nostyle.csv:2"));
  EXPECT_EQ(proxy.service.calls(), 0);

  // An unknown model fails the whole batch up front (GetModel).
  std::ofstream(Path("ok.csv"))
      << "input,output,expression\na.obj,z.obj,smile\n";
  o.jobs_file = Path("ok.csv");
  o.model.name = "missing";
  r = RunBatch(client, o, std::cerr);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kNotFound);
  EXPECT_FALSE(fs::exists(Path("z.obj")));
}

}  // namespace
}  // namespace facetune::client
