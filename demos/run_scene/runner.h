// Running a parsed scene in a btDiscreteDynamicsWorld: building the bodies, installing the
// contact model, stepping, the energy-ledger series (CSV) and the JSON summary.
#pragma once

#include <iosfwd>
#include <string>

#include "scene.h"

namespace run_scene {

// Exit statuses (a promise to users' scripts).
inline constexpr int kExitOk = 0;
inline constexpr int kExitBadScene = 2;  // bad command line, unreadable or invalid scene file
inline constexpr int kExitBlewUp = 3;    // a body's state became NaN or Inf (or overflowed)

struct RunOptions {
  std::string source = "scene";  // for messages
  std::string csvPath;           // empty: no series
  bool progress = false;         // progress lines on stderr
  bool quiet = false;            // no warnings on stderr either
};

// Runs the scene: the series to opt.csvPath, the summary as the last line of `out`,
// problems to `err`. Returns the exit status. Never throws.
int runScene(const Scene& scene, const RunOptions& opt, std::ostream& out, std::ostream& err);

}  // namespace run_scene
