# Offline validation of deploy/ (yamllint, kustomize rendering, invariants,
# kubernetes-types + tsc type check, negative self-tests); no cluster needed.
# The first run may install yamllint/nodejs/npm (apt-get) and run npm ci.
add_test(NAME deploy.validate
  COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/validate-deploy.sh)
set_tests_properties(deploy.validate PROPERTIES TIMEOUT 600 LABELS deploy)
