#!/usr/bin/env bash
# Fails on C++ files that the checked-in .clang-format (Debian 12's
# clang-format 14) would change, and on source files or functions over the
# size limits of the project's style (600 lines a file, 80 a function, in
# core/ server/ client/ trainer/ bench/; scripts/check-function-size.py).
# scripts/test.sh runs it before building.
#
#   bash scripts/check-style.sh          # check
#   bash scripts/check-style.sh --fix    # reformat in place, then check sizes
set -euo pipefail
cd "$(dirname "$0")/.."

format=""
for c in clang-format-14 clang-format; do
  if command -v "$c" >/dev/null 2>&1; then format="$c"; break; fi
done
if [[ -z "$format" ]]; then
  echo "check-style: clang-format not found (scripts/install-deps.sh installs it)" >&2
  exit 1
fi
if ! "$format" --version | grep -q "version 14\."; then
  echo "check-style: need clang-format 14 (Debian 12), found: $("$format" --version)" >&2
  exit 1
fi

mapfile -t cxx < <(git ls-files '*.cc' '*.h')
if [[ "${1:-}" == "--fix" ]]; then
  "$format" -i "${cxx[@]}"
fi
if ! "$format" --dry-run -Werror "${cxx[@]}" 2>/tmp/check-style.$$; then
  grep -E "^[^ ].*: (error|warning):" /tmp/check-style.$$ | cut -d: -f1 | sort -u |
    sed 's/^/check-style: not clang-formatted: /' >&2
  rm -f /tmp/check-style.$$
  echo "check-style: run 'bash scripts/check-style.sh --fix'" >&2
  exit 1
fi
rm -f /tmp/check-style.$$

mapfile -t sized < <(git ls-files 'core/*.cc' 'core/*.h' 'server/*.cc' 'server/*.h' \
  'client/*.cc' 'client/*.h' 'trainer/*.cc' 'trainer/*.h' 'bench/*.cc' 'bench/*.h')
python3 scripts/check-function-size.py --max-lines 80 --max-file-lines 600 "${sized[@]}"
echo "check-style: ${#cxx[@]} files formatted, ${#sized[@]} within the size limits"
