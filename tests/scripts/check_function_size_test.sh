#!/usr/bin/env bash
# scripts/check-function-size.py on generated C++: a function of 81 lines
# (as clang-tidy's readability-function-size counts them, from the line after
# the opening brace to the closing brace) fails, named with its line; 80
# passes; lambdas, class bodies and
# control blocks are not functions of their own; a 601-line file fails.
set -euo pipefail
checker="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

body() {  # N statement lines
  for ((i = 0; i < $1; ++i)); do echo "  x += $i;"; done
}
{
  echo "namespace a {"
  echo "int Long(int x) {"; body 81; echo "  return x;"; echo "}"
  echo "int AtTheLimit(int x) {"; body 78; echo "  return x;"; echo "}"
  echo "struct S {"
  echo "  int Method(int x) const {"; body 90; echo "    return x;"; echo "  }"
  echo "};"
  echo "}  // namespace a"
} > "$tmp/long.cc"
if python3 "$checker" "$tmp/long.cc" > "$tmp/out" 2>&1; then
  echo "FAIL: an 83-line function passed"; cat "$tmp/out"; exit 1
fi
grep -q "long.cc:2: Long: 83 lines (limit 80)" "$tmp/out" || { echo "FAIL: Long not named"; cat "$tmp/out"; exit 1; }
grep -q "Method: 92 lines" "$tmp/out" || { echo "FAIL: inline method not checked"; cat "$tmp/out"; exit 1; }
if grep -q "AtTheLimit" "$tmp/out"; then echo "FAIL: an 80-line function reported"; exit 1; fi

{
  echo "int Short(int x) {"
  echo "  auto f = [&](int y) {"; body 50; echo "    return y;"; echo "  };"
  echo "  if (x > 0) {"; body 10; echo "  }"
  echo "  return f(x);"
  echo "}"
} > "$tmp/lambda.cc"
python3 "$checker" "$tmp/lambda.cc" || { echo "FAIL: a 68-line function with a lambda failed"; exit 1; }

{
  echo "int F(int x) {"
  echo "  auto f = [&](int y) {"; body 80; echo "    return y;"; echo "  };"
  echo "  return f(x);"
  echo "}"
} > "$tmp/big_lambda.cc"
if python3 "$checker" "$tmp/big_lambda.cc" > "$tmp/out" 2>&1; then
  echo "FAIL: a lambda's lines did not count toward its function"; exit 1
fi

for ((i = 0; i < 601; ++i)); do echo "// line $i"; done > "$tmp/big.h"
if python3 "$checker" "$tmp/big.h" > "$tmp/out" 2>&1; then
  echo "FAIL: a 601-line file passed"; exit 1
fi
grep -q "big.h: 601 lines (limit 600)" "$tmp/out" || { echo "FAIL: file size not named"; cat "$tmp/out"; exit 1; }
echo "check-function-size: all cases as expected"
