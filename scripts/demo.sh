#!/usr/bin/env bash
# Sets up everything, builds, and runs the main demo: contact_probe on the example cases,
# then a 10-box tower through the scene runner (its JSON summary).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DBULLET_EXT_DEMOS=ON
cmake --build build -j2 --target contact_probe
./build/demos/contact_probe/contact_probe demos/cases/examples.json
cmake --build build -j2 --target run_scene
./build/demos/run_scene/run_scene demos/scenes/tower10.json --quiet | tail -n 1
