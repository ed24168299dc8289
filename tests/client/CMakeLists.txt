# End-to-end: the real `facetune` binary converting and rendering real files.
add_test(NAME client.convert_e2e
  COMMAND ${CMAKE_COMMAND} -E env FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}
    bash ${CMAKE_CURRENT_SOURCE_DIR}/convert_e2e_test.sh $<TARGET_FILE:facetune>)

# The client functions (every subcommand, batch, retries, token, balancing)
# against the real server library in-process, on loopback. The backend,
# the proxies and the ClientTest fixture are shared (client_test_fixture.h);
# one binary per concern, registered like facetune_test() but with a
# "client." prefix, so `ctest -R client` runs them with the end-to-end tests.
add_library(client_test_fixture STATIC client_test_fixture.cc)
target_link_libraries(client_test_fixture PUBLIC facetune_server_testing
  facetune_testing_net facetune_client_lib facetune_server_lib facetune_model_testing facetune_bundle facetune_mesh
  facetune_util facetune_testing GTest::gtest
  PRIVATE facetune_warnings)

function(client_server_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE client_test_fixture
    nlohmann_json::nlohmann_json GTest::gmock GTest::gtest_main
    facetune_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_PREFIX "client."
    PROPERTIES ENVIRONMENT "FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}")
endfunction()

# models, encode, decode, transfer, neutralize, interpolate, rig.
client_server_test(client_rpc_commands_test rpc_commands_test.cc)
# Deadlines, retries, the bearer token; channels, TLS and balancing.
client_server_test(client_connection_test retry_test.cc balancing_test.cc)
# Jobs files and the batch runner.
client_server_test(client_batch_test batch_spec_test.cc batch_runner_test.cc)

# The Live Link Face CSV reader of `facetune retarget --weights`.
add_executable(client_live_link_csv_test live_link_csv_test.cc)
target_link_libraries(client_live_link_csv_test PRIVATE facetune_client_lib
  GTest::gmock GTest::gtest_main facetune_warnings)
gtest_discover_tests(client_live_link_csv_test DISCOVERY_TIMEOUT 60
  TEST_PREFIX "client.")

# facetune render (client/render.h): sheets, framing, --reference, errors.
add_executable(client_render_test render_test.cc)
target_link_libraries(client_render_test PRIVATE facetune_client_lib facetune_render
  facetune_mesh facetune_util facetune_testing GTest::gtest_main
  facetune_warnings)
gtest_discover_tests(client_render_test DISCOVERY_TIMEOUT 60 TEST_PREFIX "client."
  PROPERTIES ENVIRONMENT "FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}")

# Writes the test bundle into a model repository, for end-to-end scripts
# that start the real facetune-server binary.
add_executable(write_test_bundle write_test_bundle.cc)
target_link_libraries(write_test_bundle PRIVATE facetune_model_testing
  facetune_bundle facetune_warnings)

# End-to-end: the real facetune-server binary on a loopback port and the real
# facetune binary: models, transfer, rig, a batch with a failing job, resume.
add_test(NAME client.rpc_e2e
  COMMAND ${CMAKE_COMMAND} -E env FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}
    bash ${CMAKE_CURRENT_SOURCE_DIR}/rpc_e2e_test.sh
      $<TARGET_FILE:facetune> $<TARGET_FILE:facetune-server>
      $<TARGET_FILE:write_test_bundle>)
set_tests_properties(client.rpc_e2e PROPERTIES TIMEOUT 300)
# Without openssl on PATH the end-to-end test fails (its TLS + token checks
# need it), and so do the client's TLS tests: they never skip.
add_test(NAME client.rpc_e2e_fails_without_openssl
  COMMAND bash ${PROJECT_SOURCE_DIR}/tests/testing/fails_without_openssl.sh
    "FAIL: openssl is not on PATH" bash
    ${CMAKE_CURRENT_SOURCE_DIR}/rpc_e2e_test.sh
    $<TARGET_FILE:facetune> $<TARGET_FILE:facetune-server>
    $<TARGET_FILE:write_test_bundle>)
add_test(NAME client.tls_tests_fail_without_openssl
  COMMAND bash ${PROJECT_SOURCE_DIR}/tests/testing/fails_without_openssl.sh
    "openssl is not on PATH" $<TARGET_FILE:client_connection_test>
    --gtest_filter=*Tls*:-*TlsFilesAreCheckedAndNamed)
# `facetune rig FACE OUT.glb` and ICT's ARKit rig through the Khronos
# glTF-Validator and three.js (tests/js, installed by scripts/install-deps.sh).
add_test(NAME client.rig_glb_e2e
  COMMAND ${CMAKE_COMMAND} -E env FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}
    bash ${CMAKE_CURRENT_SOURCE_DIR}/rig_glb_e2e_test.sh
      $<TARGET_FILE:facetune> $<TARGET_FILE:facetune-server>
      $<TARGET_FILE:write_test_bundle> $<TARGET_FILE:write_ict_arkit_glb>)
set_tests_properties(client.rig_glb_e2e PROPERTIES TIMEOUT 120)
# The Retarget stream through the real binaries: a hot reload and a SIGTERM
# in the middle of a stream, resumed on a second server; a Live Link Face
# CSV on the shipped ARKit model (sequence and animated .glb).
add_test(NAME client.retarget_e2e
  COMMAND ${CMAKE_COMMAND} -E env FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}
    bash ${CMAKE_CURRENT_SOURCE_DIR}/retarget_e2e_test.sh
      $<TARGET_FILE:facetune> $<TARGET_FILE:facetune-server>
      $<TARGET_FILE:write_test_bundle> ${PROJECT_SOURCE_DIR}/models)
set_tests_properties(client.retarget_e2e PROPERTIES TIMEOUT 180)
# `facetune register` through the real binaries, with the ICT prior.
add_test(NAME client.register_e2e
  COMMAND ${CMAKE_COMMAND} -E env FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}
    bash ${CMAKE_CURRENT_SOURCE_DIR}/register_e2e_test.sh
      $<TARGET_FILE:facetune> $<TARGET_FILE:facetune-server>
      $<TARGET_FILE:write_test_bundle>)
set_tests_properties(client.register_e2e PROPERTIES TIMEOUT 120)
# The three.js rig viewer in headless Chromium (SwiftShader): screenshots in
# the build tree's rig_viewer_screenshots/.
add_test(NAME client.rig_viewer
  COMMAND ${CMAKE_COMMAND} -E env FACETUNE_DATA_DIR=${FACETUNE_DATA_DIR}
    bash ${CMAKE_CURRENT_SOURCE_DIR}/rig_viewer_test.sh
      $<TARGET_FILE:write_ict_arkit_glb>
      ${CMAKE_CURRENT_BINARY_DIR}/rig_viewer_screenshots)
set_tests_properties(client.rig_viewer PROPERTIES TIMEOUT 180)
