# Sourced by the end-to-end test scripts: a temporary directory $tmp,
# removed on exit with the background process $pid (when set); fail(),
# which prints $tmp/server.log's tail when there is one; start_server.
#
#   source "$(dirname "$0")/../testing/e2e.sh"
tmp=$(mktemp -d)
pid=""
e2e_cleanup() {
  if [ -n "$pid" ]; then
    kill "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  fi
  rm -rf "$tmp"
}
trap e2e_cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  if [ -f "$tmp/server.log" ]; then
    echo "--- server log" >&2
    tail -20 "$tmp/server.log" >&2
  fi
  exit 1
}
free_port() {
  python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}
# start_server FACETUNE_SERVER REPOSITORY: facetune-server on a free
# loopback port (one intra-op thread, no reload, no health or metrics
# ports), its log in $tmp/server.log; sets $pid and $target (host:port).
start_server() {
  local port
  port=$(free_port)
  "$1" --model-repository "$2" --host 127.0.0.1 --port "$port" \
    --health-port 0 --metrics-port 0 --threads 1 --reload-seconds 0 \
    > "$tmp/server.log" 2>&1 &
  pid=$!
  target="127.0.0.1:$port"
}
