#!/usr/bin/env bash
# Sets up everything, builds with warnings as errors, and runs the whole GoogleTest suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DBULLET_EXT_WERROR=ON -DBULLET_EXT_TESTS=ON -DBULLET_EXT_DEMOS=ON
cmake --build build -j2
ctest --test-dir build --output-on-failure -j2
