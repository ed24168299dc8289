#include "tests/server/load_test_util.h"

#include <algorithm>
#include <sstream>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/mesh/draco_codec.h"
#include "core/util/limits.h"
#include "tests/core/model/test_model.h"
#include "tests/server/server_test_util.h"

namespace facetune::server::testing {
namespace {

constexpr std::chrono::seconds kProbeDeadline(2);

}  // namespace

v1::TransferRequest SmileTransferRequest(int64_t version) {
  v1::TransferRequest req;
  req.mutable_model()->set_name("ict");
  req.mutable_model()->set_version(version);
  Mesh face;
  face.positions =
      facetune::testing::IctTestModel().contents.template_mesh.positions;
  DracoEncodeOptions o;
  o.method = DracoMethod::kPositionsOnly;
  req.add_contents()->set_draco(*EncodeDraco(face, o));
  req.mutable_style()->set_expression("smile");
  return req;
}

void CallCodes::Add(const grpc::Status& s) {
  std::lock_guard<std::mutex> lock(mu_);
  ++counts_[s.error_code()];
  first_message_.emplace(s.error_code(), s.error_message());
}

int CallCodes::Count(grpc::StatusCode code) const {
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = counts_.find(code);
  return it == counts_.end() ? 0 : it->second;
}

int CallCodes::Total() const {
  std::lock_guard<std::mutex> lock(mu_);
  int total = 0;
  for (const auto& [code, n] : counts_) total += n;
  return total;
}

std::string CallCodes::Describe() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::ostringstream out;
  for (const auto& [code, n] : counts_) {
    out << "  code " << code << ": " << n << " call(s), e.g. \""
        << first_message_.at(code) << "\"\n";
  }
  return out.str();
}

std::shared_ptr<grpc::Channel> OwnConnection(const std::string& target) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  args.SetMaxReceiveMessageSize(kMaxMessageBytes);
  args.SetMaxSendMessageSize(kMaxMessageBytes);
  return grpc::CreateCustomChannel(target, grpc::InsecureChannelCredentials(),
                                   args);
}

absl::StatusOr<RunningServer> StartServerBinary(
    const std::string& binary, const std::string& repository,
    const std::vector<std::string>& args, const std::string& log_path,
    std::chrono::seconds limit) {
  RunningServer s;
  s.port = FreePort();
  facetune::testing::ServerProcessOptions o;
  o.binary = binary;
  o.args = {"--host",
            "127.0.0.1",
            "--port",
            std::to_string(s.port),
            "--model-repository",
            repository};
  // No health or metrics port unless asked for: their defaults (8081, 9090)
  // would collide between tests that run side by side.
  for (const char* port : {"--health-port", "--metrics-port"}) {
    if (std::find(args.begin(), args.end(), port) == args.end()) {
      o.args.insert(o.args.end(), {port, "0"});
    }
  }
  o.args.insert(o.args.end(), args.begin(), args.end());
  o.log_path = log_path;
  absl::StatusOr<std::unique_ptr<facetune::testing::ServerProcess>> started =
      facetune::testing::ServerProcess::Start(o);
  if (!started.ok()) return started.status();
  s.process = *std::move(started);
  absl::Status listening =
      s.process->WaitListening(s.port, static_cast<double>(limit.count()));
  if (!listening.ok()) return listening;
  s.target = absl::StrCat("127.0.0.1:", s.port);
  s.probe = grpc::CreateChannel(s.target, grpc::InsecureChannelCredentials());
  // The port listens a moment before the health service knows the name.
  const auto ready_by = std::chrono::steady_clock::now() + limit;
  while (HealthStatus(s.probe, "facetune.v1.FaceTune", kProbeDeadline) != 1) {
    if (std::chrono::steady_clock::now() > ready_by) {
      return absl::DeadlineExceededError(
          absl::StrCat("the server on ", s.target, " was not ready within ",
                       limit.count(), " s; log: ", log_path));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return s;
}

Callers::Callers(const std::string& target, int count, Call call,
                 std::function<bool(const grpc::Status&)> keep_going) {
  if (keep_going == nullptr) {
    keep_going = [](const grpc::Status& s) { return s.ok(); };
  }
  for (int i = 0; i < count; ++i) {
    threads_.emplace_back([this, i, target, call, keep_going] {
      auto stub = v1::FaceTune::NewStub(OwnConnection(target));
      while (!stop_.load()) {
        const grpc::Status s = call(i, *stub);
        codes_.Add(s);
        if (!keep_going(s)) return;
      }
    });
  }
}

Callers::~Callers() { Stop(); }

void Callers::Stop() {
  stop_.store(true);
  for (std::thread& t : threads_) {
    if (t.joinable()) t.join();
  }
}

}  // namespace facetune::server::testing
