// End to end: the real facetune-server binary on loopback ports, configured
// through the environment (deploy/README.md's contract), with a real bundle:
// health transitions, a Transfer, hot reload, SIGTERM -> exit 0.
#include <arpa/inet.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/mesh/draco_codec.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "gtest/gtest.h"
#include "tests/core/model/test_model.h"
#include "tests/server/server_test_util.h"

namespace facetune::server {
namespace {

using ::facetune::server::testing::TempRepository;

// A port that was free a moment ago.
int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  EXPECT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
  socklen_t len = sizeof(a);
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  return ntohs(a.sin_port);
}

// 1 SERVING, 2 NOT_SERVING, -code for a failed call.
int HealthStatus(const std::shared_ptr<grpc::Channel>& channel,
                 const std::string& service) {
  grpc::GenericStub stub(channel);
  std::string req = "\x0a";
  req.push_back(static_cast<char>(service.size()));
  req += service;
  grpc::Slice slice(req);
  grpc::ByteBuffer in(&slice, 1), out;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
  std::promise<grpc::Status> done;
  stub.UnaryCall(&ctx, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &in,
                 &out, [&](grpc::Status s) { done.set_value(s); });
  const grpc::Status s = done.get_future().get();
  if (!s.ok()) return -static_cast<int>(s.error_code());
  std::vector<grpc::Slice> slices;
  out.Dump(&slices);
  std::string bytes;
  for (const auto& sl : slices) {
    bytes.append(reinterpret_cast<const char*>(sl.begin()), sl.size());
  }
  return bytes.size() >= 2 && bytes[0] == '\x08' ? bytes[1] : 0;
}

bool WaitFor(const std::function<bool()>& f, std::chrono::seconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return f();
}

TEST(ServerBinaryTest, HealthTransferReloadAndSigterm) {
  TempRepository dir;
  const int port = FreePort(), health_port = FreePort();
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    setenv("FACETUNE_PORT", std::to_string(port).c_str(), 1);
    setenv("FACETUNE_HEALTH_PORT", std::to_string(health_port).c_str(), 1);
    setenv("FACETUNE_MODEL_REPOSITORY", dir.root().c_str(), 1);
    setenv("FACETUNE_THREADS", "1", 1);
    setenv("FACETUNE_MAX_INFLIGHT", "4", 1);
    setenv("FACETUNE_DRAIN_SECONDS", "5", 1);
    setenv("FACETUNE_METRICS_PORT", "0", 1);
    execl(FACETUNE_SERVER_BINARY, FACETUNE_SERVER_BINARY, "--host", "127.0.0.1",
          "--reload-seconds", "1", static_cast<char*>(nullptr));
    _exit(127);
  }
  auto health = grpc::CreateChannel(absl::StrCat("127.0.0.1:", health_port),
                                    grpc::InsecureChannelCredentials());
  auto main_channel = grpc::CreateChannel(absl::StrCat("127.0.0.1:", port),
                                          grpc::InsecureChannelCredentials());
  // Alive, not ready: the repository is empty.
  EXPECT_TRUE(WaitFor([&] { return HealthStatus(health, "") == 1; },
                      std::chrono::seconds(30)));
  EXPECT_EQ(HealthStatus(health, "facetune.v1.FaceTune"), 2);
  EXPECT_EQ(HealthStatus(main_channel, "facetune.v1.FaceTune"), 2);

  // Publish a model: the poll picks it up. FACETUNE_TEST_BUNDLE (e.g. a
  // trained smoke bundle over the ICT template) replaces the untrained one.
  if (const char* bundle = std::getenv("FACETUNE_TEST_BUNDLE")) {
    std::ifstream in(bundle, std::ios::binary);
    ASSERT_TRUE(in.good()) << bundle;
    std::ostringstream bytes;
    bytes << in.rdbuf();
    dir.AddFile("ict/2/model.ftb.tmp", bytes.str());
    std::filesystem::rename(dir.root() + "/ict/2/model.ftb.tmp",
                            dir.root() + "/ict/2/model.ftb");
  } else {
    dir.AddModel("ict", 2);
  }
  EXPECT_TRUE(
      WaitFor([&] { return HealthStatus(health, "facetune.v1.FaceTune") == 1; },
              std::chrono::seconds(30)));

  auto stub = v1::FaceTune::NewStub(main_channel);
  v1::TransferRequest req;
  req.mutable_model()->set_name("ict");
  Mesh face;
  face.positions = facetune::testing::IctTestModel().faces[1];
  DracoEncodeOptions o;
  o.method = DracoMethod::kPositionsOnly;
  req.add_contents()->set_draco(*EncodeDraco(face, o));
  req.mutable_style()->set_expression("smile");
  v1::TransferResponse r;
  grpc::ClientContext ctx;
  const grpc::Status s = stub->Transfer(&ctx, req, &r);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(r.model().version(), 2);
  ASSERT_EQ(r.meshes_size(), 1);
  EXPECT_TRUE(DecodeDracoWithTopology(
                  r.meshes(0).draco(),
                  facetune::testing::IctTestModel().contents.template_mesh)
                  .ok());

  ASSERT_EQ(kill(pid, SIGTERM), 0);
  int status = 0;
  pid_t done = 0;
  EXPECT_TRUE(WaitFor(
      [&] {
        done = waitpid(pid, &status, WNOHANG);
        return done == pid;
      },
      std::chrono::seconds(20)));
  if (done != pid) {
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
  }
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST(ServerBinaryTest, BadRepositoryExitsNonZero) {
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    execl(FACETUNE_SERVER_BINARY, FACETUNE_SERVER_BINARY, "--model-repository",
          "/nonexistent/facetune", "--port", "0", "--health-port", "0",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
}

}  // namespace
}  // namespace facetune::server
