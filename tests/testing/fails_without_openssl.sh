#!/usr/bin/env bash
# Runs a test command with a PATH that holds no openssl (an empty directory)
# and passes only when the command fails (exit status not 0), its output
# matches EXPECTED (an extended regex) and nothing in it was skipped: the
# TLS tests fail, never skip, without openssl.
#
#   fails_without_openssl.sh EXPECTED COMMAND [ARG...]
#
# COMMAND is looked up on the PATH before it is emptied.
set -uo pipefail
expected="$1"
shift
cmd=$(command -v "$1") || { echo "FAIL: $1 not found" >&2; exit 1; }
shift
empty=$(mktemp -d)
trap 'rm -rf "$empty"' EXIT
out=$(PATH="$empty" "$cmd" "$@" 2>&1)
rc=$?
printf '%s\n' "$out" | tail -40
if [ "$rc" -eq 0 ]; then
  echo "FAIL: $cmd $* passed without openssl on PATH" >&2
  exit 1
fi
if ! printf '%s\n' "$out" | grep -Eq -- "$expected"; then
  echo "FAIL: exit $rc, but the output does not say /$expected/" >&2
  exit 1
fi
if printf '%s\n' "$out" | grep -Eiq -- '\[ *SKIPPED *\]|skipping'; then
  echo "FAIL: something was skipped instead of failing" >&2
  exit 1
fi
echo "ok: exit $rc without openssl, and it says so"
