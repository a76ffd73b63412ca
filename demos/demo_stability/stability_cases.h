// The stability cases: scenes where contact methods are known to fail (a NaN direction from
// GJK, a wrong normal for a box inside a box, a thin huge box with zero margin, a phantom deep
// contact, deep penetration, a fast thin plate, a step beyond the critical one, an edge to
// cross, a 1:1000 mass ratio, a body wholly inside another), each run with every contact
// method, and a classification of each run's outcome.
//
// Shared by demo_stability (the table) and tests/stability (the suite).
//
// Every case is elastic (restitution 1, no friction): the total energy the runner reports
// (kinetic + gravity + contact potential + dissipated; Bullet's method has no contact
// potential) should stay constant, so any rise of it is energy the method injected.
//
// Outcomes, most severe first (classify() reports the first that applies):
//   1. NaN:        the runner stopped on a non-finite state (status "blew_up" with a
//                  non-finite body), or an energy row or a final position is not finite.
//   2. Explosion:  the runner stopped because Bullet removed a body whose bounding box
//                  overflowed, or some point of a dynamic body moved faster than
//                  speedFactor × v_budget, v_budget = sqrt(2 E_avail / m_min), the speed the
//                  lightest body reaches if it takes all the energy available (E_avail = the
//                  case's energy scale plus the run's own initial contact energy, which the
//                  point methods and Bullet measure differently). A point's speed is bounded
//                  by |v| + |ω| r, r the body's bounding radius.
//   3. Tunnelling: at the end of the run a watched body is on the wrong side of the body it
//                  started on (a SideCheck: its centre beneath the support's surface, or
//                  still inside the support's box).
//   4. EnergyGain: max over the run of (E(t) - E(0)) / E_scale > energyGainLimit (1 %), E(t)
//                  the runner's total energy row by row, E_scale the case's energy scale.
//   5. Stable:     none of the above.
//
// The cases (stability_cases.cpp gives each scene; all elastic, restitution 1, no friction) and
// what the volume model does in each:
//   gjk_face_overlap, inside_corner, thin_huge_box, tiny_overlap, deep_penetration,
//   fast_thin_plate, gap_crossing, mass_ratio_stack: expected to work, i.e. Stable (no energy
//     gain above 1 %, no NaN, tunnelling or explosion), and neither runner warning below;
//   beyond_critical_step (dt = 1.1 × the critical step 2 / sqrt(k / m)): Explosion, with the
//     runner's warning that dt exceeds a fraction of the critical time step;
//   wholly_inside (a box inside a static box, under gravity, no ground): Tunnelling (no force
//     while contained: the box falls through and leaves by the bottom), with the runner's
//     warning of a pair with one body wholly inside the other; its energy is still conserved.
//
// The energy scale E_scale of a case is method-independent and given in closed form by the
// case: the energy the scene can release under the volume model, i.e. the initial kinetic
// energy, plus the gravitational energy of the drop to the geometric rest position (where
// nothing stops a fall, of a free fall over the whole run), plus the volume model's initial
// contact potential φ(V0). Scenes that start resting start 1 mm above their support, so that
// E_scale is never zero.
#pragma once

#include <bullet_ext/math.h>

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "runner.h"

class btDiscreteDynamicsWorld;
class btRigidBody;

namespace demos::stability {

using bullet_ext::Vec3;
using json = nlohmann::ordered_json;

enum class Outcome { Stable, EnergyGain, NaN, Tunnelling, Explosion };
const char* outcomeName(Outcome o);  // "stable", "energy_gain", "nan", "tunnelling", "explosion"
const std::vector<Outcome>& allOutcomes();

// Thresholds of the classification.
struct ClassifyDef {
  double energyGainLimit = 0.01;  // relative to the case's energy scale
  double speedFactor = 10.0;      // explosion: speed above this many times v_budget
};
ClassifyDef defaultClassifyDef();

// A watched body that must end on the right side of its support.
//   Above:   n·(x_body - x_support) >= h (its centre above the support's surface, which lies
//            h from the support's centre along the unit n);
//   Outside: the centre outside the support's box (half extents `halfExtents`, axes of the
//            world; the support is not rotated).
// support < 0 means the world origin (a fixed reference).
struct SideCheck {
  enum class Kind { Above, Outside } kind = Kind::Above;
  int body = 0;
  int support = -1;
  Vec3 n = Vec3::UnitZ();
  double h = 0.0;
  Vec3 halfExtents = Vec3::Zero();
};

// What a run produced, the classifier's input (filled by runCase, or by hand in tests).
struct Observation {
  std::vector<double> energy;         // the runner's total energy, one value per row, in order
  double initialContactEnergy = 0.0;  // the first row's contact potential
  double maxPointSpeed = 0.0;         // the largest point-speed bound seen (m/s)
  bool nonFinite = false;             // a body state or a summary number was NaN or Inf
  bool overflowed = false;            // Bullet removed a body (its bounding box overflowed)
  std::vector<Vec3> finalPositions;   // each scene body's position at the end (NaN if unknown)
};

// What the case knows about its scene, to judge an Observation.
struct CaseLimits {
  double energyScale = 1.0;  // J, > 0
  double minMass = 1.0;      // the lightest dynamic body (kg)
  std::vector<SideCheck> sides;
};

struct Classification {
  Outcome outcome = Outcome::Stable;
  double energyGain = 0.0;      // max (E - E0) / E_scale (negative: lost only); NaN without rows
  double speedBudget = 0.0;     // v_budget (m/s)
  double speedRatio = 0.0;      // maxPointSpeed / v_budget
  bool wrongSide = false;       // some SideCheck failed
  double worstClearance = 0.0;  // smallest clearance over the checks (m; < 0: wrong side)
};

// Edge cases: (1) no energy rows: the gain is NaN and does not classify as a gain; (2) a
// non-finite energy row, speed or final position is NaN; (3) a SideCheck naming a body out of
// range is ignored.
Classification classify(const Observation& obs, const CaseLimits& limits,
                        const ClassifyDef& def = defaultClassifyDef());

// One case: a run_scene document (contact.method is replaced per run) and what to expect.
struct StabilityCase {
  std::string id;     // short name (CSV key, test name)
  std::string title;  // one line for the table
  json scene;
  CaseLimits limits;
  std::vector<double> bodyRadius;  // per scene body: bounding radius (0 for static bodies)
  // The volume model's expected outcome, and the runner warnings that must then fire.
  bool volumeExpectedToWork = true;
  Outcome volumeExpected = Outcome::Stable;
  bool expectCriticalStepWarning = false;
  bool expectContainedWarning = false;
  // Per-body settings after the world is built (e.g. zero collision margins).
  std::function<void(btDiscreteDynamicsWorld&, const std::vector<btRigidBody*>&)> onBuilt;
};

// The ten cases; `quick` shortens every run to a quarter of its steps (the outcomes of a
// quick run are not the documented ones).
std::vector<StabilityCase> stabilityCases(bool quick = false);

// The methods every case runs with (demos::allMethods()).
const std::vector<std::string>& stabilityMethods();

struct CaseRun {
  std::string caseId, method;
  Observation observation;
  Classification classification;
  std::vector<std::string> warnings;  // RunResult::summary["warnings"]
  bool criticalStepWarning = false;   // a warning that dt exceeds a fraction of the critical step
  bool containedWarning = false;      // a warning that a body lies wholly inside another
  std::string status;                 // the runner's "ok" or "blew_up"
  long long steps = 0;
  double dt = 0.0;
  double energyInitial = 0.0, energyMax = 0.0, energyFinal = 0.0;  // J (runner's totals)
  double criticalDt = 0.0;  // the smallest critical step the ledger reported (0: none)
  double wallSeconds = 0.0;
};

// Runs one case with one method. Never throws for a run that fails; throws std::runtime_error
// when the case's own scene is refused (a bug in the case).
CaseRun runCase(const StabilityCase& c, const std::string& method,
                const ClassifyDef& def = defaultClassifyDef());

}  // namespace demos::stability
