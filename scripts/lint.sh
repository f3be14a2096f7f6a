#!/usr/bin/env bash
# The format and lint checks (docs/contributing.md).
#   bash scripts/lint.sh format           # rewrite every C++ file of the tree in the house format (.clang-format)
#   bash scripts/lint.sh format --check   # list the files that differ from it and fail (the test command runs this)
#   bash scripts/lint.sh tidy [FILE...]   # clang-tidy's agreed checks (.clang-tidy) over build/compile_commands.json
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-}
files() { git ls-files -- '*.cpp' '*.hpp' '*.c' '*.h' ':!bench/results'; }
case "$mode" in
  format)
    command -v clang-format-14 >/dev/null || { echo "lint: clang-format-14 missing (apt-get install clang-format-14)" >&2; exit 1; }
    if [ "${2:-}" = --check ]; then
      bad=()
      while IFS= read -r f; do
        clang-format-14 --dry-run --Werror "$f" >/dev/null 2>&1 || bad+=("$f")
      done < <(files)
      if [ ${#bad[@]} -gt 0 ]; then
        printf 'lint: not in the house format: %s\n' "${bad[@]}" >&2
        echo "lint: ${#bad[@]} file(s) differ from .clang-format; run: bash scripts/lint.sh format" >&2
        exit 1
      fi
      echo "lint: $(files | wc -l) files in the house format"
    else
      files | xargs -r clang-format-14 -i
      echo "lint: formatted $(files | wc -l) files"
    fi
    ;;
  tidy)
    command -v run-clang-tidy-14 >/dev/null || { echo "lint: clang-tidy-14 missing (apt-get install clang-tidy-14)" >&2; exit 1; }
    [ -f build/compile_commands.json ] || { echo "lint: build/compile_commands.json missing: build first (cmake --preset release)" >&2; exit 1; }
    shift
    if [ $# -gt 0 ]; then
      run-clang-tidy-14 -quiet -p build "$@"
    else
      run-clang-tidy-14 -quiet -p build '^'"$PWD"'/(core|kernels|scene|sim|io|run|mpi|gpu|render|sweep|app)/'
    fi
    ;;
  *)
    echo "usage: bash scripts/lint.sh format [--check] | tidy [FILE...]" >&2
    exit 2
    ;;
esac
