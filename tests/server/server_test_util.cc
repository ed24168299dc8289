#include "tests/server/server_test_util.h"

#include <arpa/inet.h>
#include <grpcpp/generic/generic_stub.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <future>
#include <limits>
#include <sstream>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/model/bundle.h"
#include "tests/core/model/test_model.h"
#include "tests/testing/free_port.h"

namespace facetune::server::testing {

namespace fs = std::filesystem;

TempRepository::TempRepository() {
  const char* tmp = std::getenv("TMPDIR");
  std::string tmpl = std::string(tmp != nullptr ? tmp : "/tmp") +
                     "/facetune-server-test-XXXXXX";
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  if (mkdtemp(buf.data()) == nullptr) {
    std::perror("mkdtemp");
    std::abort();
  }
  root_ = buf.data();
}

TempRepository::TempRepository(TempRepository&& other) noexcept
    : root_(std::exchange(other.root_, std::string())) {}

TempRepository::~TempRepository() {
  if (root_.empty()) return;
  std::error_code ec;
  fs::remove_all(root_, ec);
}

std::string TempRepository::AddModel(const std::string& name, int64_t version) {
  const fs::path dir = fs::path(root_) / name / std::to_string(version);
  fs::create_directories(dir);
  const std::string path = (dir / "model.ftb").string();
  const absl::Status s =
      WriteBundle(path, facetune::testing::IctTestModel().contents);
  if (!s.ok()) {
    std::fprintf(stderr, "WriteBundle %s: %s\n", path.c_str(),
                 std::string(s.message()).c_str());
    std::abort();
  }
  return path;
}

std::string TempRepository::AddFile(const std::string& relative_path,
                                    const std::string& bytes) {
  const fs::path path = fs::path(root_) / relative_path;
  fs::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
  return path.string();
}

ServerOptions LoopbackServerOptions() {
  ServerOptions o;
  o.address = "127.0.0.1:0";
  return o;
}

absl::StatusOr<TestServer> StartTestServer(const TestServerOptions& o) {
  TestServer s;
  for (const int64_t version : o.versions) s.dir.AddModel("ict", version);
  ModelRepositoryOptions ro;
  ro.root = s.dir.root();
  absl::StatusOr<std::unique_ptr<ModelRepository>> repo =
      ModelRepository::Create(ro);
  if (!repo.ok()) return repo.status();
  s.repo = *std::move(repo);
  absl::StatusOr<std::unique_ptr<Server>> server =
      Server::Start(s.repo.get(), o.server, o.telemetry);
  if (!server.ok()) return server.status();
  s.server = *std::move(server);
  s.target = absl::StrCat("127.0.0.1:", s.server->port());
  s.channel = grpc::CreateChannel(s.target, grpc::InsecureChannelCredentials());
  s.stub = v1::FaceTune::NewStub(s.channel);
  return s;
}

TestServer StartTestServerOrDie(const TestServerOptions& o) {
  absl::StatusOr<TestServer> s = StartTestServer(o);
  if (!s.ok()) {
    std::fprintf(stderr, "StartTestServer: %s\n",
                 s.status().ToString().c_str());
    std::abort();
  }
  return *std::move(s);
}

int FreePort() {
  const absl::StatusOr<int> port = ::facetune::testing::FreeLoopbackPort();
  if (!port.ok()) {
    std::fprintf(stderr, "FreeLoopbackPort: %s\n",
                 port.status().ToString().c_str());
    std::abort();
  }
  return *port;
}

HttpResponse Http(int port, const std::string& method,
                  const std::string& path) {
  HttpResponse r;
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return r;
  timeval tv{10, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof(tv));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(port));
  std::string all;
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0) {
    const std::string req =
        method + " " + path + " HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n";
    if (send(fd, req.data(), req.size(), MSG_NOSIGNAL) ==
        static_cast<ssize_t>(req.size())) {
      char buf[4096];
      ssize_t n;
      while ((n = recv(fd, buf, sizeof(buf), 0)) > 0) all.append(buf, n);
    }
  }
  close(fd);
  const size_t end = all.find("\r\n\r\n");
  if (end == std::string::npos || all.rfind("HTTP/1.", 0) != 0 ||
      all.size() < 12) {
    return r;
  }
  r.status = std::atoi(all.c_str() + 9);
  r.headers = all.substr(0, end);
  r.body = all.substr(end + 4);
  return r;
}

double PromSample(const std::string& text, const std::string& series) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.size() > series.size() &&
        line.compare(0, series.size(), series) == 0 &&
        line[series.size()] == ' ') {
      return std::strtod(line.c_str() + series.size() + 1, nullptr);
    }
  }
  return std::numeric_limits<double>::quiet_NaN();
}

bool MakeTestPki(const std::string& dir, TestPki* pki) {
  // The TLS tests fail, never skip, without openssl.
  if (std::system("command -v openssl >/dev/null 2>&1") != 0) {
    std::fprintf(stderr,
                 "openssl is not on PATH: the TLS tests need it to make "
                 "their certificates and fail without it (install it: "
                 "scripts/install-deps.sh)\n");
    return false;
  }
  const std::string d = dir + "/";
  pki->ca_cert = d + "ca.crt";
  pki->server_cert = d + "server.crt";
  pki->server_key = d + "server.key";
  pki->client_cert = d + "client.crt";
  pki->client_key = d + "client.key";
  pki->other_client_cert = d + "other-client.crt";
  pki->other_client_key = d + "other-client.key";
  {
    std::ofstream ext(d + "server.ext");
    ext << "subjectAltName=DNS:localhost,IP:127.0.0.1\n"
           "extendedKeyUsage=serverAuth\n";
    std::ofstream cext(d + "client.ext");
    cext << "extendedKeyUsage=clientAuth\n";
  }
  const std::string key =
      "-newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes";
  const std::string ca =
      " -addext basicConstraints=critical,CA:TRUE"
      " -addext keyUsage=critical,keyCertSign,cRLSign";
  const std::string script =
      "set -e; cd '" + dir +
      "'; exec >openssl.log 2>&1; "
      "openssl req -x509 " +
      key +
      " -keyout ca.key -out ca.crt -days 1"
      " -subj /CN=facetune-test-ca" +
      ca +
      "; "
      "openssl req -x509 " +
      key +
      " -keyout other-ca.key -out other-ca.crt"
      " -days 1 -subj /CN=other-test-ca" +
      ca +
      "; "
      "openssl req " +
      key +
      " -keyout server.key -out server.csr"
      " -subj /CN=localhost; "
      "openssl x509 -req -in server.csr -CA ca.crt -CAkey ca.key"
      " -CAcreateserial -days 1 -extfile server.ext -out server.crt; "
      "openssl req " +
      key +
      " -keyout client.key -out client.csr"
      " -subj /CN=facetune-test-client; "
      "openssl x509 -req -in client.csr -CA ca.crt -CAkey ca.key"
      " -CAcreateserial -days 1 -extfile client.ext -out client.crt; "
      "openssl req " +
      key +
      " -keyout other-client.key -out other-client.csr"
      " -subj /CN=other-client; "
      "openssl x509 -req -in other-client.csr -CA other-ca.crt"
      " -CAkey other-ca.key -CAcreateserial -days 1 -extfile client.ext"
      " -out other-client.crt";
  const int rc = std::system(script.c_str());  // sh -c
  if (rc != 0) {
    std::fprintf(stderr, "openssl failed (%d); see %s/openssl.log\n", rc,
                 dir.c_str());
    return false;
  }
  return true;
}

std::string ReadFileOrDie(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  if (!in || !(bytes << in.rdbuf())) {
    std::fprintf(stderr, "cannot read %s\n", path.c_str());
    std::abort();
  }
  return bytes.str();
}

int HealthStatus(const std::shared_ptr<grpc::Channel>& channel,
                 const std::string& service,
                 std::chrono::milliseconds deadline) {
  grpc::GenericStub stub(channel);
  std::string req;
  req.push_back('\x0a');  // field 1 (service), length-delimited
  req.push_back(static_cast<char>(service.size()));
  req += service;
  grpc::Slice slice(req);
  grpc::ByteBuffer in(&slice, 1), out;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + deadline);
  std::promise<grpc::Status> done;
  stub.UnaryCall(&ctx, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &in,
                 &out, [&](grpc::Status s) { done.set_value(s); });
  const grpc::Status s = done.get_future().get();
  if (!s.ok()) return -static_cast<int>(s.error_code());
  std::vector<grpc::Slice> slices;
  if (!out.Dump(&slices).ok()) return 0;
  std::string bytes;
  for (const auto& sl : slices) {
    bytes.append(reinterpret_cast<const char*>(sl.begin()), sl.size());
  }
  // field 1 (status), varint
  return bytes.size() >= 2 && bytes[0] == '\x08' ? bytes[1] : 0;
}

}  // namespace facetune::server::testing
