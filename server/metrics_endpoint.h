// MetricsEndpoint: a minimal HTTP/1.0 server for Prometheus scrapes on its
// own port: GET (or HEAD) /metrics answers 200 with whatever `render`
// returns, as text/plain; version=0.0.4; other paths 404, other methods 405.
// One connection at a time, "Connection: close", requests up to 8 KiB,
// each read and write bounded by `io_timeout` (a stuck client delays the
// next scrape by at most that).
//
// Why not prometheus-cpp's Exposer: its civetweb (Debian's libcivetweb 1.15)
// creates every thread with a hard-coded 100 KiB stack
// (pthread_attr_setstacksize(102400), a compile-time USE_STACK_SIZE with no
// run-time option), and glibc carves static TLS out of that stack. With
// libtorch, OpenBLAS and glog loaded the TLS does not fit, pthread_create
// fails, and the Exposer throws "null context when constructing
// CivetServer. Possible problem binding to port". This endpoint runs on one
// std::thread with the default (8 MiB) stack. server/README.md, "Metrics".
//
// Thread-safety: `render` is called on the endpoint's thread only.
#ifndef FACETUNE_SERVER_METRICS_ENDPOINT_H_
#define FACETUNE_SERVER_METRICS_ENDPOINT_H_

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "absl/status/statusor.h"

namespace facetune::server {

struct MetricsEndpointOptions {
  // Address to listen on ("0.0.0.0", "127.0.0.1", "::", a host name).
  std::string host = "0.0.0.0";
  // 0 picks a free port (see MetricsEndpoint::port()).
  int port = 9090;
  // Bound on each read and write of one connection.
  std::chrono::milliseconds io_timeout{5000};
};

class MetricsEndpoint {
 public:
  using Renderer = std::function<std::string()>;

  // Binds, listens and starts the serving thread. InvalidArgument for a bad
  // host or port, Unavailable when the port cannot be bound (in use).
  static absl::StatusOr<std::unique_ptr<MetricsEndpoint>> Start(
      const MetricsEndpointOptions& options, Renderer render);
  ~MetricsEndpoint();  // stops the thread (a scrape in progress finishes)

  MetricsEndpoint(const MetricsEndpoint&) = delete;
  MetricsEndpoint& operator=(const MetricsEndpoint&) = delete;

  int port() const { return port_; }

 private:
  MetricsEndpoint(MetricsEndpointOptions options, Renderer render)
      : options_(std::move(options)), render_(std::move(render)) {}
  void Loop();
  void Serve(int fd);

  const MetricsEndpointOptions options_;
  const Renderer render_;
  int listen_fd_ = -1;
  int wake_read_fd_ = -1;  // a pipe: Loop() returns when it becomes readable
  int wake_write_fd_ = -1;
  int port_ = 0;
  std::thread thread_;
};

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_METRICS_ENDPOINT_H_
