// The stability cases and the outcome classifier (stability_cases.h).
//
// Stiffness and step of every case: a face contact of area a under the power potential
// (m = 2) is a linear spring k = kn a²; each case picks k, then kn = k / a², and the
// penetration baseline's per-point kn = k / 4 (Bullet keeps four points on a face contact,
// so the face is as stiff under both; libccd MPR keeps one point, so its face is four times
// softer). Unless a case is about the step, dt ≈ 0.01 / ω with ω = sqrt(k / m_eff): the
// symplectic Euler energy oscillates by about ω dt / 2 of the contact energy, well inside the
// 1 % gain limit.
#include "stability_cases.h"

#include <BulletCollision/CollisionShapes/btCollisionShape.h>
#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "demo_scene.h"

namespace demos::stability {
namespace {

using bullet_ext::Mat3;

constexpr double kG = 9.81;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The contact section: power potential m = 2 with face stiffness k on a face of area a.
void setStiffness(json& doc, double k, double faceArea) {
  doc["contact"]["potential"] =
      json{{"model", "power"}, {"kn", k / (faceArea * faceArea)}, {"m", 2.0}};
  doc["contact"]["penetration"] = json{{"kn", k / 4.0}, {"exponent", 1.0}};
}

// A scene of `duration` seconds at step dt (quick: a quarter of the steps).
json scene(double dt, double duration, const Vec3& gravity, bool quick) {
  long long steps = std::llround(duration / dt);
  if (quick) steps = std::max(1LL, steps / 4);
  return sceneDoc("volume", dt, steps, gravity);
}

double boxRadius(const Vec3& h) {
  return h.norm();
}

CaseLimits limitsOf(double energyScale, double minMass, std::vector<SideCheck> sides) {
  CaseLimits l;
  l.energyScale = energyScale;
  l.minMass = minMass;
  l.sides = std::move(sides);
  return l;
}

SideCheck above(int body, int support, const Vec3& n, double h) {
  SideCheck s;
  s.kind = SideCheck::Kind::Above;
  s.body = body;
  s.support = support;
  s.n = n.normalized();
  s.h = h;
  return s;
}

// 1. Two cubes of half extent 1 (Bullet's unit box), one 1.9 above the other: a full face
// overlap 0.1 deep. As hulls, so that Bullet's penetration comes from GJK/EPA. No gravity:
// the stored φ(V0) = k d² / 2 separates them.
StabilityCase gjkFaceOverlap(bool quick) {
  const double k = 1e4, a = 4.0, d = 0.1, m = 1.0;
  StabilityCase c;
  c.id = "gjk_face_overlap";
  c.title = "two unit cubes (half extent 1), centres 1.9 apart: full face overlap 0.1 (GJK/EPA)";
  c.scene = scene(1e-4, 0.05, Vec3::Zero(), quick);
  setStiffness(c.scene, k, a);
  c.scene["bodies"] = json::array({boxHullBody("ground", Vec3(1, 1, 1), 0, Vec3::Zero()),
                                   boxHullBody("top", Vec3(1, 1, 1), m, Vec3(0, 0, 1.9))});
  c.bodyRadius = {0, boxRadius(Vec3(1, 1, 1))};
  c.limits = limitsOf(0.5 * k * d * d, m, {above(1, 0, Vec3::UnitZ(), 1.0)});
  return c;
}

// 2. A cube of half extent 0.15 centred at (0.4, 0.4, 0.4) in a unit cube (half 0.5) at the
// origin: it pokes 0.05 out of three faces; a point method's answer is a face normal with
// depth 0.25 (three equal candidates), the volume model's is S_B ∝ (1, 1, 1). Box shapes:
// Bullet's box-box clipping. No gravity; overlap V0 = 0.25³.
StabilityCase insideCorner(bool quick) {
  const double k = 1e3, h = 0.15, a = 4 * h * h, m = 1.0;
  const double V0 = 0.25 * 0.25 * 0.25;
  StabilityCase c;
  c.id = "inside_corner";
  c.title =
      "cube (half 0.15) at (0.4, 0.4, 0.4) in a unit cube at the origin: face normal expected";
  c.scene = scene(3e-4, 0.15, Vec3::Zero(), quick);
  setStiffness(c.scene, k, a);
  c.scene["bodies"] = json::array({boxBody("big", Vec3::Constant(0.5), 0, Vec3::Zero()),
                                   boxBody("small", Vec3::Constant(h), m, Vec3::Constant(0.4))});
  c.bodyRadius = {0, boxRadius(Vec3::Constant(h))};
  const double kn = k / (a * a);
  SideCheck out;
  out.kind = SideCheck::Kind::Outside;
  out.body = 1;
  out.support = 0;
  out.halfExtents = Vec3::Constant(0.5);
  c.limits = limitsOf(0.5 * kn * V0 * V0, m, {out});
  return c;
}

// 3. A static 128 × 1 × 128 box (y up) with a unit box (half 0.5) resting on it, every
// collision margin set to zero after the build; both as hulls (GJK/EPA). Gravity along -y;
// the box starts 1 mm above.
StabilityCase thinHugeBox(bool quick) {
  const double k = 1e5, a = 1.0, m = 1.0, gap = 1e-3;
  StabilityCase c;
  c.id = "thin_huge_box";
  c.title = "box resting on a static 128 x 1 x 128 box, zero collision margin (GJK/EPA)";
  c.scene = scene(2e-5, 0.2, Vec3(0, -kG, 0), quick);
  setStiffness(c.scene, k, a);
  c.scene["bodies"] =
      json::array({boxHullBody("slab", Vec3(64, 0.5, 64), 0, Vec3::Zero()),
                   boxHullBody("box", Vec3::Constant(0.5), m, Vec3(0.3, 1.0 + gap, -0.2))});
  c.bodyRadius = {0, boxRadius(Vec3::Constant(0.5))};
  c.limits = limitsOf(m * kG * gap, m, {above(1, 0, Vec3::UnitY(), 0.5)});
  c.onBuilt = [](btDiscreteDynamicsWorld&, const std::vector<btRigidBody*>& bodies) {
    for (btRigidBody* b : bodies) b->getCollisionShape()->setMargin(0.0);
  };
  return c;
}

// 4. Two free boxes (half 0.1) face to face with a 0.056 mm overlap, the pair turned by 0.4 rad
// about (1, 2, 3); hulls (GJK/EPA). No gravity: they should part gently with φ(V0) = k d² / 2.
StabilityCase tinyOverlap(bool quick) {
  const double k = 1e6, h = 0.1, a = 4 * h * h, m = 1.0, d = 5.6e-5;
  const Vec3 axis(1, 2, 3);
  const double angle = 0.4;
  const Mat3 R = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  const Vec3 n = R * Vec3::UnitZ();
  const Vec3 centre(0.2, -0.1, 0.5);
  StabilityCase c;
  c.id = "tiny_overlap";
  c.title = "two free boxes face to face, 0.056 mm overlap, turned pair (GJK/EPA)";
  c.scene = scene(7e-6, 3.5e-3, Vec3::Zero(), quick);
  setStiffness(c.scene, k, a);
  c.scene["bodies"] = json::array(
      {boxHullBody("a", Vec3::Constant(h), m, centre, quat(axis, angle)),
       boxHullBody("b", Vec3::Constant(h), m, centre + n * (2 * h - d), quat(axis, angle))});
  c.bodyRadius = {boxRadius(Vec3::Constant(h)), boxRadius(Vec3::Constant(h))};
  c.limits = limitsOf(0.5 * k * d * d, m, {above(1, 0, n, 2 * h - 1e-3)});
  return c;
}

// 5. A cube (half 0.1) 90 % of its height deep in a static slab of the same thickness (half
// 0.1), its centre 0.02 above the slab's mid-plane: it must leave upwards. Hull on a box
// (GJK/EPA). No gravity.
StabilityCase deepPenetration(bool quick) {
  const double k = 1e3, h = 0.1, a = 4 * h * h, m = 1.0, d = 0.18;
  StabilityCase c;
  c.id = "deep_penetration";
  c.title = "cube 90 % deep in a slab of its thickness, centre 0.02 above the slab's mid-plane";
  c.scene = scene(3e-4, 0.1, Vec3::Zero(), quick);
  setStiffness(c.scene, k, a);
  c.scene["bodies"] =
      json::array({boxBody("slab", Vec3(1, 1, h), 0, Vec3::Zero()),
                   boxHullBody("cube", Vec3::Constant(h), m, Vec3(0.1, -0.2, h - d + h))});
  c.bodyRadius = {0, boxRadius(Vec3::Constant(h))};
  c.limits = limitsOf(0.5 * k * d * d, m, {above(1, 0, Vec3::UnitZ(), h)});
  return c;
}

// 6. A thin plate (0.4 × 0.4 × 0.02) falling flat at 20 m/s onto a static shelf of the same
// thickness, 2 mm above it. The volume model stores at most k t² / 2 = 400 J before the plate
// is wholly inside the shelf; the impact brings 200 J (depth about 0.7 t). Boxes.
StabilityCase fastThinPlate(bool quick) {
  const double k = 2e6, t = 0.02, a = 0.16, m = 1.0, v = 20.0, gap = 2e-3;
  StabilityCase c;
  c.id = "fast_thin_plate";
  c.title = "thin plate (2 cm) at 20 m/s onto a shelf of the same thickness";
  c.scene = scene(5e-6, 4e-3, Vec3(0, 0, -kG), quick);
  setStiffness(c.scene, k, a);
  json plate = boxBody("plate", Vec3(0.2, 0.2, 0.5 * t), m, Vec3(0.05, 0.02, t + gap));
  plate["linear_velocity"] = vec(Vec3(0, 0, -v));
  c.scene["bodies"] = json::array({boxBody("shelf", Vec3(1, 1, 0.5 * t), 0, Vec3::Zero()), plate});
  c.bodyRadius = {0, boxRadius(Vec3(0.2, 0.2, 0.5 * t))};
  c.limits = limitsOf(0.5 * m * v * v + m * kG * gap, m, {above(1, 0, Vec3::UnitZ(), 0.5 * t)});
  return c;
}

// 7. A box (half 0.1) dropped 1 mm onto a static ground box at dt = 1.1 × the critical step
// 2 / sqrt(k / m): the symplectic Euler step is unstable in contact.
StabilityCase beyondCriticalStep(bool quick) {
  const double k = 1e5, h = 0.1, a = 4 * h * h, m = 1.0, gap = 1e-3;
  const double critical = 2.0 / std::sqrt(k / m);
  StabilityCase c;
  c.id = "beyond_critical_step";
  c.title = "box dropped on the ground at dt = 1.1 x the critical step";
  c.scene = scene(1.1 * critical, 300 * 1.1 * critical, Vec3(0, 0, -kG), quick);
  setStiffness(c.scene, k, a);
  c.scene["bodies"] = json::array({boxBody("ground", Vec3(1, 1, h), 0, Vec3::Zero()),
                                   boxBody("box", Vec3::Constant(h), m, Vec3(0, 0, 2 * h + gap))});
  c.bodyRadius = {0, boxRadius(Vec3::Constant(h))};
  c.limits = limitsOf(m * kG * gap, m, {above(1, 0, Vec3::UnitZ(), h)});
  c.volumeExpectedToWork = false;
  c.volumeExpected = Outcome::Explosion;
  c.expectCriticalStepWarning = true;
  return c;
}

// 8. A box (half 0.15) sliding at 2 m/s, frictionless, from one static block to another
// across a 0.1 gap between them (same heights): its leading edge meets the far block's edge.
StabilityCase gapCrossing(bool quick) {
  const double k = 1e5, h = 0.15, a = 4 * h * h, m = 1.0, v = 2.0, gap = 1e-3;
  const Vec3 block(0.5, 0.5, 0.25);
  StabilityCase c;
  c.id = "gap_crossing";
  c.title = "box sliding at 2 m/s across a 0.1 gap between two blocks";
  c.scene = scene(1e-4, 0.5, Vec3(0, 0, -kG), quick);
  setStiffness(c.scene, k, a);
  json box = boxBody("box", Vec3::Constant(h), m, Vec3(-0.45, 0, block.z() + h + gap));
  box["linear_velocity"] = vec(Vec3(v, 0, 0));
  c.scene["bodies"] = json::array({boxBody("near", block, 0, Vec3(-0.55, 0, 0)),
                                   boxBody("far", block, 0, Vec3(0.55, 0, 0)), box});
  c.bodyRadius = {0, 0, boxRadius(Vec3::Constant(h))};
  c.limits = limitsOf(0.5 * m * v * v + m * kG * gap, m, {above(2, -1, Vec3::UnitZ(), block.z())});
  return c;
}

// 9. A 1000 kg box on a 1 kg box on a static ground box (all half 0.1), each 1 mm above its
// support. k = 2e7 gives a static depth of 0.5 mm under the heavy box; dt resolves the light
// box between its two contacts (ω = sqrt(2 k / 1 kg)).
StabilityCase massRatioStack(bool quick) {
  const double k = 2e7, h = 0.1, a = 4 * h * h, light = 1.0, heavy = 1000.0, gap = 1e-3;
  StabilityCase c;
  c.id = "mass_ratio_stack";
  c.title = "1000 kg box on a 1 kg box on the ground (mass ratio 1:1000)";
  c.scene = scene(5e-6, 0.06, Vec3(0, 0, -kG), quick);
  setStiffness(c.scene, k, a);
  c.scene["bodies"] =
      json::array({boxBody("ground", Vec3(1, 1, h), 0, Vec3::Zero()),
                   boxBody("light", Vec3::Constant(h), light, Vec3(0, 0, 2 * h + gap)),
                   boxBody("heavy", Vec3::Constant(h), heavy, Vec3(0, 0, 4 * h + 2 * gap))});
  c.bodyRadius = {0, boxRadius(Vec3::Constant(h)), boxRadius(Vec3::Constant(h))};
  c.limits = limitsOf(light * kG * gap + heavy * kG * 2 * gap, light,
                      {above(1, 0, Vec3::UnitZ(), h), above(2, 1, Vec3::UnitZ(), h)});
  return c;
}

// 10. A box (half 0.05) wholly inside a static box (half 0.5), 0.1 below its top, under
// gravity and with no ground: the overlap model has no force while one body contains the
// other (its known limit), so the small box falls through and leaves by the bottom; a point
// method pushes it out through the nearest face, the top. Boxes.
StabilityCase whollyInside(bool quick) {
  const double k = 1e4, h = 0.05, a = 4 * h * h, m = 1.0;
  const double V = 8 * h * h * h, kn = k / (a * a);
  StabilityCase c;
  c.id = "wholly_inside";
  c.title = "small box wholly inside a static box, under gravity (the volume model's limit)";
  c.scene = scene(1e-4, 0.5, Vec3(0, 0, -kG), quick);
  setStiffness(c.scene, k, a);
  c.scene["bodies"] = json::array({boxBody("big", Vec3::Constant(0.5), 0, Vec3::Zero()),
                                   boxBody("small", Vec3::Constant(h), m, Vec3(0.1, 0.15, 0.35))});
  c.bodyRadius = {0, boxRadius(Vec3::Constant(h))};
  // φ(V) while contained, plus a free fall over the whole run.
  const double T =
      c.scene["dt"].get<double>() * static_cast<double>(c.scene["steps"].get<long long>());
  c.limits =
      limitsOf(0.5 * kn * V * V + m * kG * 0.5 * kG * T * T, m, {above(1, 0, Vec3::UnitZ(), 0.5)});
  c.volumeExpectedToWork = false;
  c.volumeExpected = Outcome::Tunnelling;
  c.expectContainedWarning = true;
  return c;
}

Vec3 positionOf(const json& body) {
  const json& p = body.at("position");
  Vec3 x;
  for (int i = 0; i < 3; ++i)
    x[i] = p[static_cast<std::size_t>(i)].is_number() ? p[static_cast<std::size_t>(i)].get<double>()
                                                      : kNaN;
  return x;
}

bool contains(const std::string& text, const char* what) {
  return text.find(what) != std::string::npos;
}

}  // namespace

const char* outcomeName(Outcome o) {
  switch (o) {
    case Outcome::Stable:
      return "stable";
    case Outcome::EnergyGain:
      return "energy_gain";
    case Outcome::NaN:
      return "nan";
    case Outcome::Tunnelling:
      return "tunnelling";
    case Outcome::Explosion:
      return "explosion";
  }
  return "?";
}

const std::vector<Outcome>& allOutcomes() {
  static const std::vector<Outcome> o = {Outcome::Stable, Outcome::EnergyGain, Outcome::NaN,
                                         Outcome::Tunnelling, Outcome::Explosion};
  return o;
}

ClassifyDef defaultClassifyDef() {
  return ClassifyDef{};
}

Classification classify(const Observation& obs, const CaseLimits& limits, const ClassifyDef& def) {
  Classification c;
  // Energy: the largest rise over the first row, and any non-finite row.
  bool finite = !obs.nonFinite && std::isfinite(obs.maxPointSpeed);
  if (obs.energy.empty()) {
    c.energyGain = kNaN;
  } else {
    const double E0 = obs.energy.front();
    double rise = -std::numeric_limits<double>::infinity();
    for (double E : obs.energy) {
      if (!std::isfinite(E)) {
        finite = false;
        continue;
      }
      rise = std::max(rise, E - E0);
    }
    c.energyGain = std::isfinite(E0) ? rise / limits.energyScale : kNaN;
  }
  // Sides: the clearance of each watched body at the end.
  c.worstClearance = std::numeric_limits<double>::infinity();
  for (const SideCheck& s : limits.sides) {
    const int n = static_cast<int>(obs.finalPositions.size());
    if (s.body < 0 || s.body >= n || s.support >= n) continue;
    const Vec3 x = obs.finalPositions[static_cast<std::size_t>(s.body)];
    const Vec3 xs =
        s.support < 0 ? Vec3::Zero() : obs.finalPositions[static_cast<std::size_t>(s.support)];
    if (!x.allFinite() || !xs.allFinite()) {
      finite = false;
      continue;
    }
    const Vec3 r = x - xs;
    // Above: distance past the surface; Outside: how far outside the box along the best axis.
    const double clearance = s.kind == SideCheck::Kind::Above
                                 ? s.n.dot(r) - s.h
                                 : (r.cwiseAbs() - s.halfExtents).maxCoeff();
    c.worstClearance = std::min(c.worstClearance, clearance);
    if (clearance < 0) c.wrongSide = true;
  }
  if (!std::isfinite(c.worstClearance)) c.worstClearance = kNaN;
  // Speed budget: all the energy in the lightest body.
  const double available = limits.energyScale + std::max(0.0, obs.initialContactEnergy);
  c.speedBudget = std::sqrt(2.0 * available / limits.minMass);
  c.speedRatio = obs.maxPointSpeed / c.speedBudget;

  if (!finite) {
    c.outcome = Outcome::NaN;
  } else if (obs.overflowed || c.speedRatio > def.speedFactor) {
    c.outcome = Outcome::Explosion;
  } else if (c.wrongSide) {
    c.outcome = Outcome::Tunnelling;
  } else if (std::isfinite(c.energyGain) && c.energyGain > def.energyGainLimit) {
    c.outcome = Outcome::EnergyGain;
  } else {
    c.outcome = Outcome::Stable;
  }
  return c;
}

std::vector<StabilityCase> stabilityCases(bool quick) {
  return {gjkFaceOverlap(quick),     insideCorner(quick),    thinHugeBox(quick),
          tinyOverlap(quick),        deepPenetration(quick), fastThinPlate(quick),
          beyondCriticalStep(quick), gapCrossing(quick),     massRatioStack(quick),
          whollyInside(quick)};
}

const std::vector<std::string>& stabilityMethods() {
  return allMethods();
}

CaseRun runCase(const StabilityCase& c, const std::string& method, const ClassifyDef& def) {
  CaseRun run;
  run.caseId = c.id;
  run.method = method;
  json doc = c.scene;
  doc["contact"]["method"] = method;

  Observation& obs = run.observation;
  bool firstRow = true;
  run_scene::RunOptions opt;
  opt.source = c.id;
  opt.hooks.onRow = [&](const run_scene::SeriesRow& r) {
    obs.energy.push_back(r.total);
    if (firstRow) obs.initialContactEnergy = r.contact;
    firstRow = false;
  };
  // Initial speeds from the scene, then every step's.
  for (std::size_t i = 0; i < doc["bodies"].size(); ++i) {
    const json& b = doc["bodies"][i];
    const double r = i < c.bodyRadius.size() ? c.bodyRadius[i] : 0.0;
    if (r <= 0) continue;
    Vec3 v = Vec3::Zero(), w = Vec3::Zero();
    if (b.contains("linear_velocity"))
      for (int j = 0; j < 3; ++j)
        v[j] = b["linear_velocity"][static_cast<std::size_t>(j)].get<double>();
    if (b.contains("angular_velocity"))
      for (int j = 0; j < 3; ++j)
        w[j] = b["angular_velocity"][static_cast<std::size_t>(j)].get<double>();
    obs.maxPointSpeed = std::max(obs.maxPointSpeed, v.norm() + w.norm() * r);
  }
  opt.hooks.bodiesEvery = 1;
  opt.hooks.onBodies = [&](long long, const std::vector<run_scene::BodyState>& states) {
    for (std::size_t i = 0; i < states.size() && i < c.bodyRadius.size(); ++i) {
      if (c.bodyRadius[i] <= 0) continue;
      const double s = states[i].v.norm() + states[i].w.norm() * c.bodyRadius[i];
      if (!std::isfinite(s))
        obs.nonFinite = true;
      else
        obs.maxPointSpeed = std::max(obs.maxPointSpeed, s);
    }
  };
  if (c.onBuilt) {
    opt.hooks.onBuilt = [&](btDiscreteDynamicsWorld& w, bullet_ext::ContactWorld*,
                            const std::vector<btRigidBody*>& bodies) { c.onBuilt(w, bodies); };
  }

  const run_scene::RunResult result = runDoc(doc, opt);
  const json& s = result.summary;
  run.status = s.value("status", std::string("?"));
  if (s.contains("warnings")) {
    for (const auto& w : s["warnings"]) {
      run.warnings.push_back(w.get<std::string>());
      const std::string& text = run.warnings.back();
      if (contains(text, "critical time step")) run.criticalStepWarning = true;
      if (contains(text, "wholly inside")) run.containedWarning = true;
      if (contains(text, "non-finite")) obs.nonFinite = true;
      if (contains(text, "bounding box overflowed")) obs.overflowed = true;
    }
  }
  if (run.status == "blew_up" && !obs.nonFinite && !obs.overflowed) obs.nonFinite = true;
  if (s.contains("bodies")) {
    for (const auto& b : s["bodies"]) obs.finalPositions.push_back(positionOf(b));
  }
  run.steps = s.value("steps", 0LL);
  run.dt = doc["dt"].get<double>();
  run.criticalDt = summaryNumber(s, "critical_dt");
  if (!std::isfinite(run.criticalDt)) run.criticalDt = 0.0;
  run.wallSeconds = summaryNumber(s, "wall_seconds");
  if (!obs.energy.empty()) {
    run.energyInitial = obs.energy.front();
    run.energyFinal = obs.energy.back();
    run.energyMax = *std::max_element(obs.energy.begin(), obs.energy.end());
  }
  run.classification = classify(obs, c.limits, def);
  return run;
}

}  // namespace demos::stability
