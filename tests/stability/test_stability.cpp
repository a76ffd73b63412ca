// The stability suite: the outcome classifier on synthetic series, then every stability case
// (demos/demo_stability/stability_cases.h) run with every contact method. Each case test
// prints the outcome of every method and asserts what the volume model promises there: no
// energy injected (elastic cases), no NaN, tunnelling or explosion where it is expected to
// work, and, where it is expected to fail, the documented outcome with the runner's warning.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <map>
#include <string>

#include "stability_cases.h"

namespace {

using namespace demos::stability;

// ---- The classifier on synthetic observations ----

// A case scale of 1/3 J, a 0.7 kg body, one watched body above a support whose surface lies
// 0.2 above its centre.
CaseLimits syntheticLimits() {
  CaseLimits l;
  l.energyScale = 1.0 / 3.0;
  l.minMass = 0.7;
  SideCheck s;
  s.kind = SideCheck::Kind::Above;
  s.body = 1;
  s.support = 0;
  s.n = Vec3(0, 0, 1);
  s.h = 0.2;
  l.sides = {s};
  return l;
}

// A quiet run: energy oscillating by 0.1 % of the scale about -2 J, a slow body, the body
// 0.3 above its support (which itself moved).
Observation quietObservation(const CaseLimits& l) {
  Observation o;
  for (int i = 0; i < 200; ++i) o.energy.push_back(-2.0 + 1e-3 * l.energyScale * std::sin(0.1 * i));
  o.maxPointSpeed = 0.5;
  o.finalPositions = {Vec3(0.1, -0.2, 0.05), Vec3(0.15, -0.1, 0.55)};
  return o;
}

TEST(Classifier, QuietRunIsStable) {
  const CaseLimits l = syntheticLimits();
  const Classification c = classify(quietObservation(l), l);
  EXPECT_EQ(c.outcome, Outcome::Stable);
  EXPECT_NEAR(c.energyGain, 1e-3, 1e-5);
  EXPECT_NEAR(c.worstClearance, 0.3, 1e-12);
  EXPECT_FALSE(c.wrongSide);
}

TEST(Classifier, GainAboveOnePercentOfTheScaleIsEnergyGain) {
  const CaseLimits l = syntheticLimits();
  Observation o = quietObservation(l);
  // A ramp to +1.5 % of the scale, then back down: the maximum decides, not the end.
  for (int i = 0; i < 100; ++i)
    o.energy.push_back(o.energy.front() + 0.015 * l.energyScale * i / 99.0);
  o.energy.push_back(o.energy.front() - 1.0);
  const Classification c = classify(o, l);
  EXPECT_EQ(c.outcome, Outcome::EnergyGain);
  EXPECT_NEAR(c.energyGain, 0.015, 1e-12);
  // The same ramp to 0.9 % is below the limit.
  Observation small = quietObservation(l);
  small.energy.push_back(small.energy.front() + 0.009 * l.energyScale);
  EXPECT_EQ(classify(small, l).outcome, Outcome::Stable);
  // A lossy run (energy only falls) is stable with a negative change.
  Observation lossy = quietObservation(l);
  for (std::size_t i = 0; i < lossy.energy.size(); ++i)
    lossy.energy[i] = -2.0 - 0.5 * static_cast<double>(i);
  const Classification cl = classify(lossy, l);
  EXPECT_EQ(cl.outcome, Outcome::Stable);
  EXPECT_EQ(cl.energyGain, 0.0);  // the first row is the maximum
}

TEST(Classifier, NonFiniteEnergyPositionOrStateIsNaN) {
  const CaseLimits l = syntheticLimits();
  Observation a = quietObservation(l);
  a.energy[57] = std::nan("");
  EXPECT_EQ(classify(a, l).outcome, Outcome::NaN);
  Observation b = quietObservation(l);
  b.finalPositions[1].y() = std::nan("");
  EXPECT_EQ(classify(b, l).outcome, Outcome::NaN);
  Observation c = quietObservation(l);
  c.nonFinite = true;
  EXPECT_EQ(classify(c, l).outcome, Outcome::NaN);
  Observation d = quietObservation(l);
  d.energy.back() = INFINITY;
  EXPECT_EQ(classify(d, l).outcome, Outcome::NaN);
  // NaN wins over every other failure.
  Observation e = quietObservation(l);
  e.energy[3] = std::nan("");
  e.overflowed = true;
  e.finalPositions[1].z() = -5;
  EXPECT_EQ(classify(e, l).outcome, Outcome::NaN);
}

TEST(Classifier, SpeedFarAboveTheBudgetIsExplosion) {
  const CaseLimits l = syntheticLimits();
  Observation o = quietObservation(l);
  o.initialContactEnergy = 0.25;
  // v_budget = sqrt(2 (1/3 + 0.25) / 0.7): the scale plus the run's own contact energy.
  const double budget = std::sqrt(2.0 * (1.0 / 3.0 + 0.25) / 0.7);
  o.maxPointSpeed = 10.5 * budget;
  Classification c = classify(o, l);
  EXPECT_EQ(c.outcome, Outcome::Explosion);
  EXPECT_NEAR(c.speedBudget, budget, 1e-12);
  EXPECT_NEAR(c.speedRatio, 10.5, 1e-12);
  o.maxPointSpeed = 9.5 * budget;
  EXPECT_EQ(classify(o, l).outcome, Outcome::Stable);
  // Bullet removing an overflowed body is an explosion whatever the speed seen.
  o.overflowed = true;
  EXPECT_EQ(classify(o, l).outcome, Outcome::Explosion);
  // Explosion wins over tunnelling and gain.
  Observation p = quietObservation(l);
  p.maxPointSpeed = 20 * budget;
  p.finalPositions[1].z() = -1;
  p.energy.push_back(p.energy.front() + l.energyScale);
  EXPECT_EQ(classify(p, l).outcome, Outcome::Explosion);
}

TEST(Classifier, WrongSideOfTheSupportIsTunnelling) {
  const CaseLimits l = syntheticLimits();
  // The support's surface is at 0.05 + 0.2 = 0.25; the body's centre at 0.24 is beneath it.
  Observation o = quietObservation(l);
  o.finalPositions[1].z() = 0.24;
  Classification c = classify(o, l);
  EXPECT_EQ(c.outcome, Outcome::Tunnelling);
  EXPECT_NEAR(c.worstClearance, -0.01, 1e-12);
  // The support's own position counts: moved down with the body, the body is fine again.
  o.finalPositions[0].z() = -0.1;
  EXPECT_EQ(classify(o, l).outcome, Outcome::Stable);
  // Tunnelling wins over gain.
  Observation g = quietObservation(l);
  g.finalPositions[1].z() = -3;
  g.energy.push_back(g.energy.front() + l.energyScale);
  EXPECT_EQ(classify(g, l).outcome, Outcome::Tunnelling);
  // Along a tilted normal: n = (1, 0, 1)/√2, the centre 0.3 along n but h = 0.35.
  CaseLimits tilted = l;
  tilted.sides[0].n = Vec3(1, 0, 1).normalized();
  tilted.sides[0].h = 0.35;
  Observation t = quietObservation(l);
  t.finalPositions[1] = t.finalPositions[0] + 0.3 * tilted.sides[0].n + Vec3(0, 0.7, 0);
  EXPECT_EQ(classify(t, tilted).outcome, Outcome::Tunnelling);
  tilted.sides[0].h = 0.25;
  EXPECT_EQ(classify(t, tilted).outcome, Outcome::Stable);
}

TEST(Classifier, StillInsideTheSupportBoxIsTunnelling) {
  CaseLimits l = syntheticLimits();
  l.sides[0].kind = SideCheck::Kind::Outside;
  l.sides[0].halfExtents = Vec3(0.5, 0.4, 0.3);
  Observation o = quietObservation(l);
  // Inside on every axis (offsets 0.45, 0.35, 0.25 from the support's centre).
  o.finalPositions[1] = o.finalPositions[0] + Vec3(-0.45, 0.35, 0.25);
  EXPECT_EQ(classify(o, l).outcome, Outcome::Tunnelling);
  // Out along y alone is outside.
  o.finalPositions[1] = o.finalPositions[0] + Vec3(-0.45, -0.41, 0.25);
  const Classification c = classify(o, l);
  EXPECT_EQ(c.outcome, Outcome::Stable);
  EXPECT_NEAR(c.worstClearance, 0.01, 1e-12);
}

TEST(Classifier, NoRowsGiveNoGain) {
  const CaseLimits l = syntheticLimits();
  Observation o = quietObservation(l);
  o.energy.clear();
  const Classification c = classify(o, l);
  EXPECT_TRUE(std::isnan(c.energyGain));
  EXPECT_EQ(c.outcome, Outcome::Stable);
}

// ---- The cases ----

StabilityCase findCase(const std::string& id) {
  for (StabilityCase& c : stabilityCases(false))
    if (c.id == id) return c;
  ADD_FAILURE() << "no case " << id;
  return {};
}

// Runs the case with every method, prints each outcome, returns them by method.
std::map<std::string, CaseRun> runAll(const StabilityCase& c) {
  std::map<std::string, CaseRun> runs;
  for (const std::string& m : stabilityMethods()) {
    CaseRun r = runCase(c, m);
    const Classification& k = r.classification;
    std::cout << "[ outcome  ] " << c.id << " " << m << ": " << outcomeName(k.outcome) << "  gain "
              << k.energyGain << "  speed/budget " << k.speedRatio << "  clearance "
              << k.worstClearance << "  status " << r.status << "  dt/critical "
              << (r.criticalDt > 0 ? r.dt / r.criticalDt : 0.0) << "  warnings "
              << r.warnings.size() << "\n";
    for (const std::string& w : r.warnings) std::cout << "[  warning ]   " << w << "\n";
    runs.emplace(m, std::move(r));
  }
  return runs;
}

// What the volume model promises in a case (its header's expectation).
void checkVolume(const StabilityCase& c, const CaseRun& v) {
  const Classification& k = v.classification;
  EXPECT_EQ(k.outcome, c.volumeExpected) << c.id << ": volume gave " << outcomeName(k.outcome)
                                         << ", expected " << outcomeName(c.volumeExpected);
  EXPECT_EQ(v.criticalStepWarning, c.expectCriticalStepWarning) << c.id;
  EXPECT_EQ(v.containedWarning, c.expectContainedWarning) << c.id;
  // Every case is elastic: within the critical step the model injects no energy, even where
  // it fails for lack of a restoring force (wholly inside: φ is constant while contained).
  if (!c.expectCriticalStepWarning) {
    EXPECT_LE(k.energyGain, 0.01) << c.id;
  }
  if (c.volumeExpectedToWork) {
    EXPECT_EQ(v.status, "ok") << c.id;
    EXPECT_FALSE(k.wrongSide) << c.id;
    EXPECT_LT(k.speedRatio, 2.0) << c.id;
  }
}

// The baselines' outcomes measured on this build, asserted where they are far from every
// threshold (energy gain at least 2.5 times the 1 % limit or below a third of it, speed ratio
// far from 10, clearances of centimetres) and follow from how the method works. They document
// the baselines' behaviour; they are not promises.
struct Baseline {
  const char* caseId;
  const char* method;
  Outcome outcome;
  const char* why;
};
const Baseline kBaselines[] = {
    // Bullet's impulses: penetration recovery (Baumgarte, erp 0.2 of the depth per step) turns
    // an initial overlap into kinetic energy that no potential accounts for.
    {"gjk_face_overlap", "bullet", Outcome::EnergyGain,
     "0.1 overlap pushed out at about 0.2 d / dt"},
    {"inside_corner", "bullet", Outcome::EnergyGain, "0.25 deep overlap pushed out"},
    {"deep_penetration", "bullet", Outcome::EnergyGain, "0.18 deep overlap pushed out"},
    {"wholly_inside", "bullet", Outcome::EnergyGain, "contained box pushed out through the top"},
    // The hulls' collision margin lies outside the hull: a 0.056 mm overlap is seen as about
    // 4 mm (two 2 mm margins), and pushed out at about 0.2 × 4 mm / 7 µs.
    {"tiny_overlap", "bullet", Outcome::Explosion, "margins turn 0.056 mm into a deep contact"},
    // No stiffness, hence no critical step: impulses do not care about dt / critical.
    {"beyond_critical_step", "bullet", Outcome::Stable, "impulses have no critical step"},
    {"fast_thin_plate", "bullet", Outcome::Stable, "1 µm of travel per step: no tunnelling"},
    {"gap_crossing", "bullet", Outcome::Stable, "rigid contact, no lip"},
    // The penalty at Bullet's points: the manifold gains points over the first steps of a
    // contact, so the force (and the energy) is not a function of the configuration.
    {"gjk_face_overlap", "penetration", Outcome::EnergyGain, "manifold fills over steps"},
    {"inside_corner", "penetration", Outcome::EnergyGain, "manifold fills over steps"},
    {"tiny_overlap", "penetration", Outcome::EnergyGain, "manifold fills over steps"},
    {"deep_penetration", "penetration", Outcome::EnergyGain, "manifold fills over steps"},
    {"wholly_inside", "penetration", Outcome::EnergyGain, "manifold fills over steps"},
    {"gap_crossing", "penetration", Outcome::EnergyGain, "the far block's edge adds points"},
    {"mass_ratio_stack", "penetration", Outcome::Explosion,
     "the light box squeezed between points"},
    // Four points in parallel are the volume model's face stiffness: beyond its critical step.
    {"beyond_critical_step", "penetration", Outcome::Explosion, "unstable step"},
    // libccd MPR: one point per pair at k / 4, its normal along the line of centres.
    {"beyond_critical_step", "penetration_mpr", Outcome::Explosion, "unstable step"},
    {"fast_thin_plate", "penetration_mpr", Outcome::Tunnelling,
     "k/4 stores 100 J < 200 J before the flip"},
    {"deep_penetration", "penetration_mpr", Outcome::Tunnelling,
     "normal along the centres: pushed out sideways"},
};

void checkBaselines(const StabilityCase& c, const std::map<std::string, CaseRun>& runs) {
  for (const Baseline& b : kBaselines) {
    if (c.id != b.caseId) continue;
    const Outcome got = runs.at(b.method).classification.outcome;
    EXPECT_EQ(got, b.outcome) << c.id << " " << b.method << ": measured " << outcomeName(b.outcome)
                              << " (" << b.why << "), now " << outcomeName(got);
  }
}

TEST(StabilityCases, TenCasesWithDistinctIdsAndSaneLimits) {
  const std::vector<StabilityCase> cases = stabilityCases(false);
  ASSERT_EQ(cases.size(), 10u);
  for (std::size_t i = 0; i < cases.size(); ++i) {
    EXPECT_GT(cases[i].limits.energyScale, 0) << cases[i].id;
    EXPECT_EQ(cases[i].bodyRadius.size(), cases[i].scene["bodies"].size()) << cases[i].id;
    for (std::size_t j = 0; j < i; ++j) EXPECT_NE(cases[i].id, cases[j].id);
  }
}

class Case : public ::testing::TestWithParam<std::string> {};

TEST_P(Case, VolumeKeepsItsPromise) {
  const StabilityCase c = findCase(GetParam());
  const std::map<std::string, CaseRun> runs = runAll(c);
  checkVolume(c, runs.at("volume"));
  checkBaselines(c, runs);
}

INSTANTIATE_TEST_SUITE_P(Stability, Case,
                         ::testing::Values("gjk_face_overlap", "inside_corner", "thin_huge_box",
                                           "tiny_overlap", "deep_penetration", "fast_thin_plate",
                                           "beyond_critical_step", "gap_crossing",
                                           "mass_ratio_stack", "wholly_inside"),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

}  // namespace
