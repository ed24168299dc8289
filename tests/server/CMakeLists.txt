# Helpers of the server and client tests (server_test_util.h): a temporary
# model repository with the IctTestModel bundle, the server library started
# on it in-process, a free port, HTTP GET, Prometheus text lookup, a
# throwaway PKI (no GoogleTest in it);
# load_test_util.h: the real binary started and ready, callers on their own
# connections, a tally of status codes.
add_library(facetune_server_testing STATIC server_test_util.cc
  load_test_util.cc)
target_link_libraries(facetune_server_testing
  PUBLIC facetune_server_lib facetune_model_testing facetune_bundle
    facetune_proto facetune_testing_net gRPC::grpc++
  PRIVATE facetune_mesh absl::strings facetune_warnings)

# In-process tests of facetune-server's library against a real model bundle
# (tests/core/model's IctTestModel, written into a temporary repository).
facetune_test(server_model_repository_test
  SOURCES model_repository_test.cc
  LIBS facetune_server_testing facetune_server_lib facetune_model_testing
    facetune_bundle)

facetune_test(server_service_test
  SOURCES facetune_service_test.cc
  LIBS facetune_server_testing facetune_server_lib facetune_model_testing
    facetune_bundle facetune_mesh facetune_gltf GTest::gmock)

facetune_test(server_retarget_stream_test
  SOURCES retarget_stream_test.cc
  LIBS facetune_server_testing facetune_server_lib facetune_model_testing
    facetune_mesh GTest::gmock)

facetune_test(server_register_test
  SOURCES register_test.cc
  LIBS facetune_server_testing facetune_server_lib facetune_data facetune_mesh
    GTest::gmock)

# A test of the real facetune-server binary, which it starts (posix_spawn)
# on free loopback ports.
function(facetune_server_binary_test name source)
  facetune_test(${name}
    SOURCES ${source}
    LIBS facetune_server_testing facetune_testing_net facetune_model_testing
      facetune_bundle facetune_mesh facetune_proto gRPC::grpc++ absl::strings)
  target_compile_definitions(${name} PRIVATE
    FACETUNE_SERVER_BINARY="$<TARGET_FILE:facetune-server>")
  add_dependencies(${name} facetune-server)
endfunction()

facetune_server_binary_test(server_binary_test server_binary_test.cc)
# Drain: the real binary under 8 concurrent callers, SIGTERM, three times:
# every call ends OK or UNAVAILABLE, readiness goes NOT_SERVING first and the
# process exits 0.
facetune_server_binary_test(server_drain_test drain_test.cc)

# Metrics (HTTP endpoint, Prometheus series from real calls), bearer-token
# auth and TLS / mTLS (certificates made with the openssl CLI at test time).
facetune_test(server_telemetry_test
  SOURCES prometheus_telemetry_test.cc
  LIBS facetune_server_testing facetune_server_lib facetune_model_testing
    facetune_bundle facetune_mesh facetune_gltf GTest::gmock)

facetune_test(server_auth_tls_test
  SOURCES auth_tls_test.cc
  LIBS facetune_server_testing facetune_server_lib facetune_model_testing
    facetune_bundle GTest::gmock)
# Without openssl on PATH the TLS tests (in-process and on the real binary)
# fail with a message saying so; none skips.
add_test(NAME server.tls_tests_fail_without_openssl
  COMMAND bash ${PROJECT_SOURCE_DIR}/tests/testing/fails_without_openssl.sh
    "openssl is not on PATH" $<TARGET_FILE:server_auth_tls_test>
    --gtest_filter=ServerTlsTest.*)
add_test(NAME server.binary_tls_test_fails_without_openssl
  COMMAND bash ${PROJECT_SOURCE_DIR}/tests/testing/fails_without_openssl.sh
    "openssl is not on PATH" $<TARGET_FILE:server_binary_test>
    --gtest_filter=*Tls*)

# The bearer token on the real binary, given by FACETUNE_AUTH_TOKEN and by
# --auth-token-file: never in its output (start-up, calls, shutdown, --help,
# a rejected token) nor in a rejected call's message; calls without it or
# with a wrong one are UNAUTHENTICATED and counted in /metrics.
facetune_server_binary_test(server_auth_binary_test auth_binary_test.cc)
target_link_libraries(server_auth_binary_test PRIVATE GTest::gmock)

# --workers / --threads defaults (server/thread_defaults.h, header-only).
facetune_test(server_thread_defaults_test SOURCES thread_defaults_test.cc)
target_include_directories(server_thread_defaults_test PRIVATE
  ${PROJECT_SOURCE_DIR})

# WorkerPool: per-thread init before the first task, draining on destruction.
facetune_test(server_worker_pool_test SOURCES worker_pool_test.cc
  LIBS facetune_server_lib)

# --pin-workers: which CPUs each worker gets, and pinning a thread.
facetune_test(server_cpu_affinity_test SOURCES cpu_affinity_test.cc
  LIBS facetune_server_lib GTest::gmock)

# server/wire.h: request messages -> FaceModel requests, errors, outputs.
facetune_test(server_wire_test SOURCES wire_test.cc
  LIBS facetune_server_lib facetune_model_testing facetune_bundle facetune_mesh
    GTest::gmock)

# Hot reload under load: 8 callers while a version is published, one removed,
# a corrupt one published and a bundle replaced in place; no call fails and
# answers switch versions in order.
facetune_server_binary_test(server_reload_test reload_test.cc)

# 500 idle connections (each its own TCP connection, counted with `ss`) do
# not starve real calls.
facetune_server_binary_test(server_idle_connections_test
  idle_connections_test.cc)

# Memory limits: a burst of 64 MiB requests and of batches at and beyond the
# batch limit keeps the server's peak RSS bounded; every call gets a precise
# code.
facetune_server_binary_test(server_memory_limits_test memory_limits_test.cc)

# MemoryBudget: reservations up to the capacity, released once.
facetune_test(server_memory_budget_test SOURCES memory_budget_test.cc
  LIBS facetune_server_lib GTest::gmock)
