#!/usr/bin/env bash
# Validates deploy/ offline (no cluster), as ctest's deploy.validate:
#   1. yamllint -s over deploy/base and deploy/overlays (deploy/.yamllint);
#   2. renders deploy/base and deploy/overlays/production with
#      deploy/validate/kustomize_lite.py (Debian 12 ships no usable
#      kustomize) and, when a `kubectl` with kustomize is on PATH, renders
#      with it too and requires identical objects;
#   3. checks cross-object invariants (deploy/validate/manifests.py check):
#      selectors, ports, probes, the flag contract (workers from limits.cpu,
#      1 thread each), drain timing, hardening;
#   4. type-checks every rendered object with the npm package
#      kubernetes-types and `tsc --noEmit --strict` (excess-property checks
#      catch misspelled fields, types catch mistyped ones);
#   5. negative self-tests: copies with a misspelled field, a string port and
#      a misspelled nested probe field must each fail tsc, and a too-short
#      grace period, FACETUNE_WORKERS not from the container's limits.cpu and
#      FACETUNE_THREADS from limits.cpu must each fail step 3; otherwise the
#      checks prove nothing;
#   6. lints the root Dockerfile with the npm package dockerfile-utils (the
#      VS Code Docker extension's linter; unknown instructions, bad ports,
#      ...), and a copy with a misspelled instruction must fail.
#
# Installs what it lacks, idempotently: yamllint, python3-yaml, nodejs and
# npm with apt-get (root or sudo), then `npm ci` in deploy/validate (cached
# in deploy/validate/node_modules, redone only when package-lock.json
# changes). FACETUNE_SKIP_APT_UPDATE=1: no `apt-get update` before
# installing.
#
#   bash scripts/validate-deploy.sh
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
deploy="$root/deploy"
validate="$deploy/validate"
start=$(date +%s.%N)  # for the final timing

# Debian's python3 (its python3-yaml / python3-grpcio), not a pyenv shim on PATH.
py=/usr/bin/python3
[[ -x "$py" ]] || py=python3

say() { echo "validate-deploy: $*"; }
fail() {
  echo "validate-deploy: FAIL: $*" >&2
  exit 1
}

# --- Tools ------------------------------------------------------------------
apt_missing=()
command -v yamllint >/dev/null || apt_missing+=(yamllint)
"$py" -c 'import yaml' 2>/dev/null || apt_missing+=(python3-yaml)
command -v node >/dev/null || apt_missing+=(nodejs)
command -v npm >/dev/null || apt_missing+=(npm)
if ((${#apt_missing[@]})); then
  say "installing ${apt_missing[*]} (apt-get)"
  sudo=""
  [[ $(id -u) -eq 0 ]] || sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  [[ -n "${FACETUNE_SKIP_APT_UPDATE:-}" ]] || $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${apt_missing[@]}" \
    >/dev/null || fail "apt-get install ${apt_missing[*]} failed"
fi

# npm ci only when the lock file changed since the last install; one
# installer at a time (ctest runs from several build trees share the cache).
stamp="$validate/node_modules/.facetune-lock-stamp"
tsc="$validate/node_modules/typescript/bin/tsc"
(
  flock 9
  if ! cmp -s "$validate/package-lock.json" "$stamp" 2>/dev/null || [[ ! -f "$tsc" ]]; then
    say "npm ci in deploy/validate"
    (cd "$validate" && npm ci --no-audit --no-fund --loglevel=error) ||
      fail "npm ci failed (registry unreachable? see above)"
    cp "$validate/package-lock.json" "$stamp"
  fi
) 9>"${TMPDIR:-/tmp}/facetune-validate-deploy.lock"

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# --- 1. yamllint ------------------------------------------------------------
yamllint -s -c "$deploy/.yamllint" "$deploy/base" "$deploy/overlays" ||
  fail "yamllint found problems (above)"
say "yamllint: ok"

# --- 2. render --------------------------------------------------------------
targets=(base overlays/production)
for t in "${targets[@]}"; do
  out="$tmp/$(basename "$t").yaml"
  "$py" "$validate/kustomize_lite.py" "$deploy/$t" >"$out" ||
    fail "rendering deploy/$t failed"
  if kubectl kustomize --help >/dev/null 2>&1; then
    kubectl kustomize "$deploy/$t" >"$tmp/kubectl.yaml" 2>"$tmp/kubectl.err" ||
      fail "kubectl kustomize deploy/$t failed: $(cat "$tmp/kubectl.err")"
    "$py" "$validate/manifests.py" compare "$out" "$tmp/kubectl.yaml" ||
      fail "kustomize_lite.py and kubectl kustomize disagree on deploy/$t"
    say "render deploy/$t: $(grep -c '^kind:' "$out") objects, identical to kubectl kustomize"
  else
    say "render deploy/$t: $(grep -c '^kind:' "$out") objects (no kubectl: cross-check skipped)"
  fi
done

# --- 3. invariants ----------------------------------------------------------
for t in "${targets[@]}"; do
  "$py" "$validate/manifests.py" check "$tmp/$(basename "$t").yaml" ||
    fail "deploy/$t breaks the invariants above"
done
# Each deliberate error (manifests.py BREAKS) must fail: a grace period
# shorter than the drain; FACETUNE_WORKERS from requests.cpu or from another
# container's limit; FACETUNE_THREADS from limits.cpu (the old contract).
breaks=$("$py" "$validate/manifests.py" breaks)
for b in $breaks; do
  if "$py" "$validate/manifests.py" check "$tmp/production.yaml" --break "$b" 2>/dev/null; then
    fail "self-test: the invariant check accepted the deliberate error '$b'"
  fi
done
say "invariants: ok (and each deliberate error is rejected: $breaks)"

# --- 4 and 5. type check, with negative copies --------------------------------
for t in "${targets[@]}"; do
  name=$(basename "$t")
  mkdir -p "$tmp/ts/$name"
  negatives=$("$py" "$validate/manifests.py" to-ts "$tmp/$name.yaml" "$tmp/ts/$name")
done
cat >"$tmp/ts/tsconfig.json" <<EOF
{
  "compilerOptions": {
    "strict": true, "noEmit": true, "noUnusedLocals": true,
    "exactOptionalPropertyTypes": true,
    "module": "commonjs", "target": "es2020", "types": [],
    "baseUrl": ".",
    "paths": {"kubernetes-types/*": ["$validate/node_modules/kubernetes-types/*"]}
  },
  "include": ["*/*.ts"]
}
EOF
# One tsc run for all files (startup dominates); sort the errors by file.
set +e
(cd "$tmp/ts" && node "$tsc" -p tsconfig.json --pretty false) >"$tmp/tsc.out" 2>&1
set -e
for t in "${targets[@]}"; do
  name=$(basename "$t")
  if grep -q "^$name/manifests.ts" "$tmp/tsc.out"; then
    grep "^$name/manifests.ts" "$tmp/tsc.out" >&2
    fail "deploy/$t: rendered objects do not type-check against kubernetes-types (above; line numbers refer to the generated .ts)"
  fi
done
if grep -v -E '^[a-z]+/(manifests|neg_[a-z]+)\.ts\(' "$tmp/tsc.out" | grep -q .; then
  cat "$tmp/tsc.out" >&2
  fail "tsc did not run cleanly"
fi
say "type check (kubernetes-types $(node -p "require('$validate/node_modules/kubernetes-types/package.json').version"), tsc $(node "$tsc" --version | cut -d' ' -f2) --strict): ok"
for n in $negatives; do
  for t in "${targets[@]}"; do
    name=$(basename "$t")
    grep -q "^$name/$n.ts" "$tmp/tsc.out" ||
      fail "self-test: tsc accepted $name/$n.ts, a copy with a deliberate error"
  done
done
say "self-test: tsc rejects each deliberate error ($negatives)"

# --- 6. Dockerfile lint -----------------------------------------------------
dfu="$validate/node_modules/dockerfile-utils/bin/dockerfile-utils"
node "$dfu" lint "$root/Dockerfile" >"$tmp/dfu.out" 2>&1 || {
  cat "$tmp/dfu.out" >&2
  fail "Dockerfile lint (dockerfile-utils) found problems (above)"
}
sed 's/^ENTRYPOINT /ENTRYPIONT /' "$root/Dockerfile" >"$tmp/Dockerfile.bad"
if node "$dfu" lint "$tmp/Dockerfile.bad" >/dev/null 2>&1; then
  fail "self-test: dockerfile-utils accepted a misspelled instruction"
fi
say "Dockerfile lint: ok (and a misspelled instruction is rejected)"

say "ok in $("$py" -c "import time; print(f'{time.time() - $start:.1f}')") s"
