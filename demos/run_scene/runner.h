// Running a parsed scene in a btDiscreteDynamicsWorld: building the bodies, installing the
// contact model, stepping, the energy-ledger series (CSV) and the JSON summary.
#pragma once

#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include "scene.h"

class btDiscreteDynamicsWorld;
class btRigidBody;
namespace bullet_ext {
class ContactWorld;
}

namespace run_scene {

// Exit statuses (a promise to users' scripts).
inline constexpr int kExitOk = 0;
inline constexpr int kExitBadScene = 2;  // bad command line, unreadable or invalid scene file
inline constexpr int kExitBlewUp = 3;    // a body's state became NaN or Inf (or overflowed)

// One row of the series: the state after `step` steps (the CSV's columns).
struct SeriesRow {
  long long step = 0;
  double time = 0;
  double kinetic = 0, gravity = 0, contact = 0, dissipated = 0, total = 0;
  int contacts = 0;
  Vec3 p = Vec3::Zero(), L = Vec3::Zero();  // linear and angular momentum (about the origin)
  double dissipatedDamping = 0, dissipatedFriction = 0, maxOverlapRatio = 0, criticalDt = 0;
};

// One body's state: the frame U the scene gave, in the world, and the velocity of its origin.
struct BodyState {
  Pose3 X_WU;
  Vec3 v = Vec3::Zero();
  Vec3 w = Vec3::Zero();
};

// What a program embedding the runner (the demos) can watch; everything is optional. The
// hooks run inside Bullet's step (its tick callbacks): they must not throw.
struct RunHooks {
  // After the world is built and the contact model installed (nullptr for "bullet"): a
  // chance to set per-body models or materials. bodies[i] is scene.bodies[i].
  std::function<void(btDiscreteDynamicsWorld&, bullet_ext::ContactWorld*,
                     const std::vector<btRigidBody*>& bodies)>
      onBuilt;
  // Every row of the series, in order (also when no CSV is written).
  std::function<void(const SeriesRow&)> onRow;
  // Every `bodiesEvery` steps (0: never), after the step: the state after `step` steps.
  long long bodiesEvery = 0;
  std::function<void(long long step, const std::vector<BodyState>&)> onBodies;
};

struct RunOptions {
  std::string source = "scene";  // for messages
  std::string csvPath;           // empty: no series
  bool progress = false;         // progress lines on stderr
  bool quiet = false;            // no warnings on stderr either
  RunHooks hooks;
};

// Runs the scene: the series to opt.csvPath, the summary as the last line of `out`,
// problems to `err`. Returns the exit status. Never throws.
int runScene(const Scene& scene, const RunOptions& opt, std::ostream& out, std::ostream& err);

// The same, with the summary returned as JSON (see run_scene --help for its fields); its
// "status" is "ok", "blew_up" or "bad_scene" (then "error" holds the message).
struct RunResult {
  int exitStatus = kExitOk;
  nlohmann::ordered_json summary;
};
RunResult runSceneCollect(const Scene& scene, const RunOptions& opt, std::ostream& err);

}  // namespace run_scene
