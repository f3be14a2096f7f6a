#!/usr/bin/env bash
# The test command (also what CI runs): installs what is missing, checks the format, builds everything, runs ctest,
# then the unit tests under ASan + UBSan and a 60-second fuzzing session (docs/robustness.md).
# SHOAL_TEST_QUICK=1 skips the two sanitizer steps.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
# The house format first: it takes seconds, and a file that differs fails the run (.clang-format).
bash scripts/lint.sh format --check
cmake --preset release >/dev/null
cmake --build build -j"$(nproc)"
# The GPU kernel tests must run here (Mesa llvmpipe is installed above), not skip.
SHOAL_REQUIRE_GPU="${SHOAL_REQUIRE_GPU:-1}" ctest --test-dir build --output-on-failure -j"$(nproc)" --timeout 900
if [ "${SHOAL_TEST_QUICK:-0}" != 1 ]; then
  bash scripts/sanitize.sh asan
  bash scripts/sanitize.sh fuzz 60
fi
