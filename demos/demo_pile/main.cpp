// demo_pile: random convex hulls poured from a hopper into a box-shaped container, in waves,
// settled with friction, for each contact method and time step: the angle of repose and the
// height of the centre heap measured from the final body poses, the energy dissipated, the
// residual motion and the cost per simulated second.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <btBulletDynamicsCommon.h>
#include <bullet_ext/bullet_shapes.h>

#include "demo_scene.h"
#include "demo_text.h"
#include "gnuplot.h"

namespace {

using demos::json;
using bullet_ext::ConvexPolyhedron;
using bullet_ext::Mat3;
using bullet_ext::Vec3;

constexpr const char* kDemo = "demo_pile";
constexpr double kPi = 3.14159265358979323846;

constexpr const char* kFooter = R"(SCENE
  N random convex hulls (--grains, default 1000; seeded by --seed): each the hull of 8 to 20
  points spread over an ellipsoid of semi-axes s*(a, b, c), s uniform in [2, 3] cm, a, b, c
  uniform in [0.7, 1] (so 3 to 6 cm across), every point a vertex of its hull; density
  2500 kg/m^3 (about 50 g each). Container: static boxes, a floor (top at z = 0) and four
  walls 0.25 m high around a 1.2 m x 1.2 m inside. Pour: a hopper over the centre of the
  floor, columns on a 6.2 cm square grid within --hopper-radius (default 0.28 m: 69
  columns) of the centre. Every --wave-period (default 0.06 s) a wave drops one grain per
  column, randomly turned, moving down at 0.5 m/s, its lowest vertex 5 mm above the highest
  point of the released grains that could touch it (or the floor): the spout rides on the
  growing heap, so grains land at about 0.6 m/s, which soft penalty contacts at a
  millisecond step resolve. Until its wave a grain is parked, at rest and without gravity,
  on a sparse lattice 2 m beside the container (no contacts). The run lasts the pour
  (waves x period) plus --settle (default 0.4 s). Gravity 9.81 m/s^2, every body kept
  awake. Contact for every method: friction 0.5, restitution 0.3; no rolling resistance
  (the library has none; the volume model's patch damping and patch friction act over the
  contact patch).
    volume           power potential m = 2 with kn (--kn, default 8e9 N/m^5): a patch of
                     area S is a spring kn S^2; patch damping and friction (defaults).
    penetration      F = kn_p d at Bullet's points (GJK/EPA manifolds, up to 4 points a
                     pair), kn_p = kn S_p^2 / 4 with S_p twice the grains' mean face area
                     (--pen-kn overrides), so 4 points are as stiff as that volume patch.
    penetration_mpr  the same law at libccd MPR's one point per pair, kn_p = kn S_p^2.
    bullet           Bullet's impulses; each body's Bullet friction sqrt(0.5) and
                     restitution sqrt(0.3) (Bullet multiplies the two bodies' values).
  Default runs (cut to fit about 6 minutes): volume at 1e-3 and 7e-4 s, penetration_mpr at
  1e-3 s, bullet at 1/240 and 1/360 s. --all: volume 1e-3, 7e-4 and 5e-4, penetration 1e-3,
  penetration_mpr 1e-3 and 7e-4, bullet 1/60, 1/240, 1/360 and 1e-3 (about 3 times longer).
  --quick: 100 grains, hopper radius 0.1 m (9 columns), settle 0.3 s, one dt per method
  (all four methods).

MEASURES (from the final body poses: a centre heap, free of the walls)
  Heap centre: the mean horizontal position of the grains. Each grain's top is its highest
  vertex; r is the horizontal distance of its centre from the heap centre. Profile: the
  radius is cut into rings one mean grain diameter wide; a ring's surface height h(r) is the
  highest top among the grains whose centres lie in it (rings with fewer than 3 grains are
  dropped). Heap height H: the largest h. Angle of repose: a least-squares line
  h = h0 - tan(theta) r fitted to the rings on the flank, those with 0.15 H < h < 0.85 H
  (this leaves out the flat top under the hopper and the toe, where the heap thins to
  single grains); theta = atan of minus its slope, in degrees. The same fit in each of the
  four quadrants about the centre gives the spread (min and max of the four; n/a when a
  quadrant has fewer than 3 flank rings). Runout: the radius within which 95 % of the
  grains' centres lie. At walls: grains whose centre is within their radius + 2 mm of a
  wall (0 means the heap stands free of the walls, as the measure assumes).
  Residual motion: the final kinetic energy, and creep, the grains' mean displacement over
  the last fifth of the run (mm). Energy: E_mech = kinetic + gravity + contact potential.
  Parked grains carry no gravity, so E = 0 at the start and each release brings its
  m g z + m v^2 / 2 ("injected"). E - E0: E_mech minus the injected energy at the end (what
  the heap lost); dissipated: what the penalty ledger counts; ledger error: max over the
  series rows of |E_mech + dissipated - injected| / (total injected) (for bullet, which
  reports no dissipation, it is Bullet's own loss). Cost: wall seconds per simulated second
  (the machine may be shared) and this process's processor seconds per simulated second.
  Warnings: the runner's (RunResult summary), e.g. dt above 0.3 of the critical step, or a
  body wholly inside another; the volume runs are chosen so that none fire.

OUTPUT
  DIR/demo_pile.csv          one row per run: the figures above.
  DIR/demo_pile_series.csv   run,method,dt,time,kinetic,energy_change,dissipated,contacts.
  DIR/demo_pile_profile.csv  run,method,dt,r,h,grains,fit_h (fit_h: the fitted line on the
                             rings used by the fit, empty elsewhere).
  DIR/demo_pile.png          kinetic energy (log scale) and active contacts against time, one
                             line per run: kinetic energy stays up while the waves land and
                             falls by orders of magnitude once a heap settles after the pour.
  DIR/demo_pile_profile.png  the heap's surface height against radius per run (points), the
                             fitted flank (dashed) and its angle in the key.
  stdout: a markdown table, then a JSON line with every run's figures.)";

struct Case {
  std::string method;
  double dt = 0;
};

struct Grain {
  std::vector<Vec3> vertices;  // about the hull's centroid
  double mass = 0;
  double radius = 0;  // largest vertex distance from the centroid
};

struct Sample {
  double time = 0, kinetic = 0, energyChange = 0, dissipated = 0;
  int contacts = 0;
};

struct Ring {
  double r = 0, h = 0;
  int grains = 0;
  bool fitted = false;
};

struct Fit {
  double angleDeg = NAN, h0 = NAN, slope = NAN;
  int rings = 0;
};

struct Outcome {
  Case c;
  std::string label, status, error;
  long long steps = 0, stepsRequested = 0;
  double simTime = 0, wall = 0, cpu = 0, criticalDt = NAN, ledgerError = NAN;
  double energyChange = NAN, dissipated = NAN, finalKinetic = NAN, creepMm = NAN;
  double height = NAN, runout = NAN, maxOverlap = NAN;
  Fit fit;
  double quadrantMin = NAN, quadrantMax = NAN;
  int maxContacts = 0, atWalls = -1;
  std::size_t released = 0;
  double injected = NAN;
  std::vector<std::string> warnings;
  std::vector<Sample> series;
  std::vector<Ring> profile;
};

using demos::dtLabel;
using demos::fmtNum;
using demos::numberOrNull;
using demos::processSeconds;

double faceArea(const ConvexPolyhedron& P, int f) {
  const int* idx = P.face(f);
  Vec3 twice = Vec3::Zero();
  for (int i = 0; i < P.faceSize(f); ++i) {
    twice += P.vertices[static_cast<std::size_t>(idx[i])].cross(
        P.vertices[static_cast<std::size_t>(idx[(i + 1) % P.faceSize(f)])]);
  }
  return 0.5 * twice.norm();
}

// One grain: points on an ellipsoid, at least 0.3 of the scale apart, whose hull keeps them all
// (every point a vertex, so the scene parser has nothing to drop) and has 8 to 20 vertices.
Grain makeGrain(std::mt19937& rng, double density, double& faceAreaSum, int& faceCount) {
  std::uniform_real_distribution<double> scale(0.02, 0.03), axis(0.7, 1.0);
  std::uniform_int_distribution<int> count(8, 20);
  std::normal_distribution<double> g(0.0, 1.0);
  for (;;) {
    const double s = scale(rng);
    const Vec3 semi(s * axis(rng), s * axis(rng), s * axis(rng));
    const int n = count(rng);
    std::vector<Vec3> pts;
    for (int tries = 0; static_cast<int>(pts.size()) < n && tries < 2000; ++tries) {
      const Vec3 u = Vec3(g(rng), g(rng), g(rng)).normalized();
      const Vec3 p = semi.cwiseProduct(u);
      bool apart = true;
      for (const Vec3& q : pts) apart = apart && (p - q).norm() > 0.3 * s;
      if (apart) pts.push_back(p);
    }
    if (static_cast<int>(pts.size()) < n) continue;
    ConvexPolyhedron P;
    try {
      P = bullet_ext::makeConvexHull(pts);
    } catch (const bullet_ext::InvalidInput&) {
      continue;
    }
    if (P.numVertices() != n) continue;
    Grain grain;
    for (const Vec3& v : P.vertices) {
      grain.vertices.push_back(v - P.centroid);
      grain.radius = std::max(grain.radius, (v - P.centroid).norm());
    }
    grain.mass = density * P.volume;
    for (int f = 0; f < P.numFaces(); ++f) {
      faceAreaSum += faceArea(P, f);
      ++faceCount;
    }
    return grain;
  }
}

Mat3 randomRotation(std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  q.normalize();
  return q.toRotationMatrix();
}

// The container (static boxes: a floor whose top is z = 0 and four walls) and the pour.
struct PourDef {
  double halfWidth = 0.6;      // inner half width of the square container (m)
  double wallHeight = 0.25;    // wall height above the floor (m)
  double hopperRadius = 0.28;  // release columns within this radius of the centre (m)
  double spacing = 0.062;      // column spacing (m): more than twice the largest grain radius
  double gap = 0.005;          // release height above the local surface (m)
  double period = 0.06;        // time between waves (s)
  double speed = 0.5;          // release speed, downwards (m/s): a grain clears its height in a period
};
constexpr int kFirstGrain = 5;  // bodies 0..4: floor and walls
constexpr double kG = 9.81;

struct Pile {
  std::vector<Grain> grains;
  std::vector<Mat3> orientation;          // at release
  std::vector<Vec3> parked;               // reservoir positions, far from the container
  std::vector<Eigen::Vector2d> columns;   // release columns (x, y)
  std::vector<Eigen::Vector2d> jitter;    // each grain's offset from its column
  double meanFaceArea = 0, meanDiameter = 0, totalMass = 0;
  int waves = 0;
};

// The grains, their release orientations and the hopper's columns: a square grid of `spacing`
// within hopperRadius of the centre; wave k releases grains k*C .. k*C + C - 1 (C columns), one
// per column. Until its release a grain is parked on a sparse lattice beside the container.
Pile makePile(int n, const PourDef& pour, unsigned seed) {
  std::mt19937 rng(seed);
  Pile pile;
  double faceSum = 0;
  int faces = 0;
  for (int i = 0; i < n; ++i) {
    pile.grains.push_back(makeGrain(rng, 2500.0, faceSum, faces));
    pile.meanDiameter += 2 * pile.grains.back().radius / n;
    pile.totalMass += pile.grains.back().mass;
  }
  pile.meanFaceArea = faceSum / faces;
  const int half = static_cast<int>(pour.hopperRadius / pour.spacing) + 1;
  for (int i = -half; i <= half; ++i)
    for (int j = -half; j <= half; ++j)
      if (std::hypot(i, j) * pour.spacing <= pour.hopperRadius)
        pile.columns.emplace_back((i + 0.5) * pour.spacing, (j + 0.5) * pour.spacing);
  const int C = static_cast<int>(pile.columns.size());
  pile.waves = (n + C - 1) / C;
  std::uniform_real_distribution<double> jitter(-0.004, 0.004);
  const int side = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  for (int k = 0; k < n; ++k) {
    pile.orientation.push_back(randomRotation(rng));
    pile.jitter.emplace_back(jitter(rng), jitter(rng));
    pile.parked.emplace_back(pour.halfWidth + 2.0 + 0.08 * (k % side), 0.08 * (k / side - side / 2), 0.5);
  }
  return pile;
}

// The penalty per contact point: a patch of twice the mean face area, S_p = 2 S_f, as stiff as
// the volume model's kn S_p², shared by Bullet's (up to) 4 points or carried by MPR's one.
double penetrationKn(const Pile& pile, double kn, double given, const std::string& method) {
  if (given > 0) return given;
  const double patch = 2 * pile.meanFaceArea;
  const double face = kn * patch * patch;
  return method == "penetration_mpr" ? face : face / 4;
}

json pileScene(const Pile& pile, const PourDef& pour, const Case& c, double kn, double penKn, long long steps,
               long long every) {
  json doc = demos::sceneDoc(c.method, c.dt, steps, Vec3(0, 0, -kG));
  doc["output_every"] = every;
  json& contact = doc["contact"];
  contact["potential"] = json{{"model", "power"}, {"kn", kn}, {"m", 2.0}};
  if (c.method == "bullet") {
    contact["restitution"] = std::sqrt(0.3);
    contact["friction"] = std::sqrt(0.5);
  } else {
    contact["restitution"] = 0.3;
    contact["friction"] = 0.5;
    contact["patch_damping"] = true;
    contact["penetration"] = json{{"kn", penetrationKn(pile, kn, penKn, c.method)}, {"exponent", 1.0}};
  }
  // Floor (top at z = 0) and walls, 5 cm thick, as static boxes.
  const double L = pour.halfWidth, t = 0.05, H = pour.wallHeight;
  doc["bodies"].push_back(demos::boxBody("floor", Vec3(L + 2 * t, L + 2 * t, t), 0.0, Vec3(0, 0, -t)));
  doc["bodies"].push_back(demos::boxBody("wall+x", Vec3(t, L + 2 * t, 0.5 * H), 0.0, Vec3(L + t, 0, 0.5 * H)));
  doc["bodies"].push_back(demos::boxBody("wall-x", Vec3(t, L + 2 * t, 0.5 * H), 0.0, Vec3(-L - t, 0, 0.5 * H)));
  doc["bodies"].push_back(demos::boxBody("wall+y", Vec3(L, t, 0.5 * H), 0.0, Vec3(0, L + t, 0.5 * H)));
  doc["bodies"].push_back(demos::boxBody("wall-y", Vec3(L, t, 0.5 * H), 0.0, Vec3(0, -L - t, 0.5 * H)));
  for (std::size_t i = 0; i < pile.grains.size(); ++i) {
    const Eigen::Quaterniond q(pile.orientation[i]);
    doc["bodies"].push_back(demos::hullBody("g" + std::to_string(i), pile.grains[i].vertices, pile.grains[i].mass,
                                            pile.parked[i], json::array({q.x(), q.y(), q.z(), q.w()})));
  }
  return doc;
}

// The hopper during a run: parked grains carry no gravity and rest; wave k (at time k*period)
// moves one grain onto each column, at rest, its lowest vertex `gap` above the highest point of
// any released grain whose footprint may reach the column (or the floor), and gives it gravity.
class Hopper {
 public:
  Hopper(const Pile& pile, const PourDef& pour) : m_pile(pile), m_pour(pour) {}

  void onBuilt(const std::vector<btRigidBody*>& bodies) {
    m_bodies.assign(bodies.begin() + kFirstGrain, bodies.end());
    m_X_UB.clear();
    for (std::size_t i = 0; i < m_bodies.size(); ++i) {
      const Eigen::Quaterniond q(m_pile.orientation[i]);
      const btTransform X_WU(btQuaternion(q.x(), q.y(), q.z(), q.w()), bullet_ext::toBullet(m_pile.parked[i]));
      m_X_UB.push_back(X_WU.inverse() * m_bodies[i]->getWorldTransform());
      m_bodies[i]->setGravity(btVector3(0, 0, 0));
    }
  }

  // Releases the waves due by `time`; returns the gravity energy the released grains bring.
  double releaseDue(double time) {
    double added = 0;
    const std::size_t n = m_bodies.size(), C = m_pile.columns.size();
    while (m_released < n && time + 1e-9 >= static_cast<double>(m_released / C) * m_pour.period) {
      const std::size_t wave = m_released / C;
      for (; m_released < n && m_released / C == wave; ++m_released) added += release(m_released, m_released % C);
    }
    return added;
  }
  std::size_t released() const { return m_released; }

 private:
  double release(std::size_t i, std::size_t column) {
    const Grain& g = m_pile.grains[i];
    const Mat3& R = m_pile.orientation[i];
    const Eigen::Vector2d xy = m_pile.columns[column] + m_pile.jitter[i];
    double lo = 1e300;
    for (const Vec3& v : g.vertices) lo = std::min(lo, (R * v).z());
    double surface = 0;
    for (std::size_t k = 0; k < m_released; ++k) {
      const btRigidBody* b = m_bodies[k];
      const btTransform& X = b->getWorldTransform();
      const Eigen::Vector2d d = Eigen::Vector2d(X.getOrigin().x(), X.getOrigin().y()) - xy;
      if (d.norm() > g.radius + m_pile.grains[k].radius) continue;
      const auto* shape = static_cast<const btConvexShape*>(b->getCollisionShape());
      const btVector3 up = X.getBasis().transpose() * btVector3(0, 0, 1);
      surface = std::max(surface, (X * shape->localGetSupportingVertex(up)).z());
    }
    const Vec3 p(xy.x(), xy.y(), surface + m_pour.gap - lo);
    const Eigen::Quaterniond q(R);
    const btTransform X_WU(btQuaternion(q.x(), q.y(), q.z(), q.w()), bullet_ext::toBullet(p));
    btRigidBody* b = m_bodies[i];
    const btTransform X_WB = X_WU * m_X_UB[i];
    b->setWorldTransform(X_WB);
    b->setInterpolationWorldTransform(X_WB);
    b->setLinearVelocity(btVector3(0, 0, -m_pour.speed));
    b->setAngularVelocity(btVector3(0, 0, 0));
    b->setInterpolationLinearVelocity(btVector3(0, 0, -m_pour.speed));
    b->setInterpolationAngularVelocity(btVector3(0, 0, 0));
    b->setGravity(btVector3(0, 0, -kG));
    b->activate(true);
    const double m = 1.0 / b->getInvMass();
    return m * (kG * X_WB.getOrigin().z() + 0.5 * m_pour.speed * m_pour.speed);
  }

  const Pile& m_pile;
  PourDef m_pour;
  std::vector<btRigidBody*> m_bodies;
  std::vector<btTransform> m_X_UB;
  std::size_t m_released = 0;
};

Fit fitFlank(std::vector<Ring>& rings, double H) {
  double n = 0, sr = 0, sh = 0, srr = 0, srh = 0;
  for (Ring& g : rings) {
    g.fitted = g.h > 0.15 * H && g.h < 0.85 * H;
    if (!g.fitted) continue;
    n += 1;
    sr += g.r;
    sh += g.h;
    srr += g.r * g.r;
    srh += g.r * g.h;
  }
  Fit f;
  f.rings = static_cast<int>(n);
  const double den = n * srr - sr * sr;
  if (n < 3 || den <= 0) return f;
  f.slope = (n * srh - sr * sh) / den;
  f.h0 = (sh - f.slope * sr) / n;
  f.angleDeg = std::atan(-f.slope) * 180 / kPi;
  return f;
}

// Rings of width w about the centre from the grains whose centres pass `keep`.
std::vector<Ring> profileOf(const std::vector<double>& r, const std::vector<double>& top, double w,
                            const std::vector<bool>& keep) {
  std::map<int, Ring> rings;
  for (std::size_t i = 0; i < r.size(); ++i) {
    if (!keep[i]) continue;
    const int k = static_cast<int>(r[i] / w);
    Ring& g = rings[k];
    g.r = (k + 0.5) * w;
    g.h = g.grains == 0 ? top[i] : std::max(g.h, top[i]);
    ++g.grains;
  }
  std::vector<Ring> out;
  for (auto& [k, g] : rings)
    if (g.grains >= 3) out.push_back(g);
  return out;
}

void measureHeap(const Pile& pile, const PourDef& pour, const std::vector<run_scene::BodyState>& bodies,
                 Outcome& o) {
  const std::size_t n = pile.grains.size();
  Vec3 centre = Vec3::Zero();
  for (std::size_t i = 0; i < n; ++i) centre += bodies[i + kFirstGrain].X_WU.p / static_cast<double>(n);
  std::vector<double> r(n), top(n), az(n);
  o.atWalls = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const bullet_ext::Pose3& X = bodies[i + kFirstGrain].X_WU;
    const double wallGap = pour.halfWidth - X.p.head<2>().cwiseAbs().maxCoeff();
    if (wallGap < pile.grains[i].radius + 0.002) ++o.atWalls;
    const Vec3 d = X.p - centre;
    r[i] = d.head<2>().norm();
    az[i] = std::atan2(d.y(), d.x());
    top[i] = -1e300;
    for (const Vec3& v : pile.grains[i].vertices) top[i] = std::max(top[i], (X * v).z());
  }
  const double w = pile.meanDiameter;
  o.profile = profileOf(r, top, w, std::vector<bool>(n, true));
  o.height = 0;
  for (const Ring& g : o.profile) o.height = std::max(o.height, g.h);
  o.fit = fitFlank(o.profile, o.height);
  std::vector<double> rs = r;
  std::sort(rs.begin(), rs.end());
  o.runout = rs[static_cast<std::size_t>(0.95 * static_cast<double>(n - 1))];
  // Quadrants about the centre.
  o.quadrantMin = 1e300;
  o.quadrantMax = -1e300;
  for (int q = 0; q < 4; ++q) {
    std::vector<bool> keep(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double a = az[i] + kPi;  // [0, 2π]
      keep[i] = std::min(3, static_cast<int>(a / (0.5 * kPi))) == q;
    }
    std::vector<Ring> rings = profileOf(r, top, w, keep);
    double Hq = 0;
    for (const Ring& g : rings) Hq = std::max(Hq, g.h);
    const Fit f = fitFlank(rings, Hq);
    if (!std::isfinite(f.angleDeg)) {
      o.quadrantMin = o.quadrantMax = NAN;
      break;
    }
    o.quadrantMin = std::min(o.quadrantMin, f.angleDeg);
    o.quadrantMax = std::max(o.quadrantMax, f.angleDeg);
  }
}

Outcome runCase(const Pile& pile, const PourDef& pour, const Case& c, double kn, double penKn, double duration) {
  Outcome o;
  o.c = c;
  o.label = c.method + " dt " + dtLabel(c.dt);
  // A series row about every 10 ms (the hopper acts at rows); body states at each tenth of the run.
  long long steps = std::max(10LL, std::llround(duration / c.dt));
  const long long every = std::max(1LL, std::llround(0.01 / c.dt));
  const long long tenth = (steps / 10 + every - 1) / every * every;
  steps = 10 * tenth;
  o.stepsRequested = steps;
  const json doc = pileScene(pile, pour, c, kn, penKn, steps, every);

  // Energy: E0 = 0 (parked grains carry no gravity); each release adds m g z, counted in
  // `injected`; the drift is the ledger's total minus what the releases brought.
  Hopper hopper(pile, pour);
  std::vector<Sample> series;
  double injected = 0, worstDrift = 0;
  std::vector<run_scene::BodyState> atFourFifths, last;
  run_scene::RunOptions opt;
  opt.hooks.onBuilt = [&](btDiscreteDynamicsWorld&, bullet_ext::ContactWorld*,
                          const std::vector<btRigidBody*>& bodies) { hopper.onBuilt(bodies); };
  opt.hooks.onRow = [&](const run_scene::SeriesRow& r) {
    const double mech = r.kinetic + r.gravity + r.contact;
    worstDrift = std::max(worstDrift, std::abs(r.total - injected));
    series.push_back(Sample{r.time, r.kinetic, mech - injected, r.dissipated, r.contacts});
    injected += hopper.releaseDue(r.time);
  };
  opt.hooks.bodiesEvery = tenth;
  opt.hooks.onBodies = [&](long long step, const std::vector<run_scene::BodyState>& bodies) {
    if (step == 8 * tenth) atFourFifths = bodies;
    last = bodies;
  };

  const double cpu0 = processSeconds();
  const run_scene::RunResult r = demos::runDoc(doc, opt);
  o.cpu = processSeconds() - cpu0;
  const json& s = r.summary;
  o.status = s.value("status", std::string("?"));
  if (s.contains("error")) o.error = s["error"].get<std::string>();
  o.steps = s.value("steps", 0LL);
  o.simTime = demos::summaryNumber(s, "sim_time");
  o.wall = demos::summaryNumber(s, "wall_seconds");
  o.criticalDt = demos::summaryNumber(s, "critical_dt");
  o.maxOverlap = demos::summaryNumber(s, "max_overlap_ratio");
  o.maxContacts = s.value("max_contacts", 0);
  o.released = hopper.released();
  o.injected = injected;
  o.ledgerError = injected > 0 ? worstDrift / injected : NAN;
  if (s.contains("warnings"))
    for (const auto& w : s["warnings"]) o.warnings.push_back(w.get<std::string>());
  o.series = std::move(series);
  if (!o.series.empty()) {
    o.energyChange = o.series.back().energyChange;
    o.dissipated = c.method == "bullet" ? NAN : o.series.back().dissipated;
    o.finalKinetic = o.series.back().kinetic;
  }
  if (o.status == "ok" && o.steps == steps && !last.empty() && o.released == pile.grains.size()) {
    measureHeap(pile, pour, last, o);
    if (!atFourFifths.empty()) {
      double sum = 0;
      for (std::size_t i = kFirstGrain; i < last.size(); ++i)
        sum += (last[i].X_WU.p - atFourFifths[i].X_WU.p).norm();
      o.creepMm = 1e3 * sum / static_cast<double>(last.size() - kFirstGrain);
    }
  }
  return o;
}

// Colour by method (volume blue, penetration red, penetration_mpr orange, bullet green), lighter
// for each further dt of the same method.
std::string colourOf(const std::vector<Outcome>& runs, std::size_t i) {
  static const std::map<std::string, std::vector<const char*>> palette = {
      {"volume", {"#1f4e9c", "#4f8fd6", "#9cc3ee"}},
      {"penetration", {"#b2182b", "#e06060", "#f4a6a6"}},
      {"penetration_mpr", {"#d95f02", "#f39a4a", "#fbc99a"}},
      {"bullet", {"#1b7837", "#5aae61", "#a6dba0"}}};
  std::size_t rank = 0;
  for (std::size_t k = 0; k < i; ++k) rank += runs[k].c.method == runs[i].c.method ? 1 : 0;
  const auto& p = palette.at(runs[i].c.method);
  return p[std::min(rank, p.size() - 1)];
}

std::string seriesChart(const std::string& csv, const std::string& png, const std::vector<Outcome>& runs,
                        int grains) {
  auto curves = [&](int column) {
    std::ostringstream p;
    p << "plot ";
    for (std::size_t i = 0; i < runs.size(); ++i) {
      p << (i ? ", \\\n     " : "") << "'" << csv << "' using 4:(strcol(1) eq '" << runs[i].label << "' ? $"
        << column << " : NaN) with lines lw 1.6 lc rgb '" << colourOf(runs, i) << "' title '" << runs[i].label << "'";
    }
    return p.str();
  };
  std::ostringstream s;
  s << "set terminal pngcairo size 1100,700 noenhanced font ',11'\n"
    << "set output '" << png << "'\n"
    << "set datafile separator ','\n"
    << "set multiplot layout 2,1 title 'Pile of " << grains
    << " random convex hulls poured into a box (mu = 0.5, e = 0.3)'\n"
    << "set grid\nset key at screen 0.99,0.9 right top\nset xlabel 'time (s)'\n"
    << "set lmargin at screen 0.08\nset rmargin at screen 0.72\n"
    << "set title 'kinetic energy'\nset ylabel 'J'\nset logscale y\n"
    << curves(5) << "\n"
    << "unset logscale y\nset key off\nset title 'active contacts'\nset ylabel 'pairs (bullet: manifolds)'\nset yrange [0:*]\n"
    << curves(8) << "\n"
    << "unset multiplot\n";
  return s.str();
}

std::string profileChart(const std::string& csv, const std::string& png, const std::vector<Outcome>& runs) {
  std::ostringstream p;
  p << "plot ";
  bool first = true;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (runs[i].profile.empty()) continue;
    const std::string sel = "strcol(1) eq '" + runs[i].label + "'";
    p << (first ? "" : ", \\\n     ") << "'" << csv << "' using 4:(" << sel
      << " ? $5 : NaN) with linespoints pt 7 ps 0.6 lw 1.2 lc rgb '" << colourOf(runs, i) << "' title '" << runs[i].label
      << " (" << fmtNum(runs[i].fit.angleDeg) << " deg)', \\\n     '" << csv << "' using 4:(" << sel
      << " ? $7 : NaN) with lines dt 2 lw 2 lc rgb '" << colourOf(runs, i) << "' notitle";
    first = false;
  }
  if (first) p << "0 notitle";
  std::ostringstream s;
  s << "set terminal pngcairo size 1100,700 noenhanced font ',11'\n"
    << "set output '" << png << "'\n"
    << "set datafile separator ','\n"
    << "set datafile missing ''\n"
    << "set title 'Heap profile: highest grain top per ring against radius; dashed: flank fit (angle in the key)'\n"
    << "set grid\nset key outside right top\nset xlabel 'radius from the heap centre (m)'\n"
    << "set ylabel 'surface height (m)'\nset yrange [0:*]\nset xrange [0:*]\n"
    << p.str() << "\n";
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "demo_pile: random convex hulls (8 to 20 vertices, 3 to 6 cm) poured in waves from a "
      "hopper into a box-shaped container, with friction, until the heap rests, for the "
      "overlap-volume model, the penetration penalty (Bullet's points and libccd MPR's) and "
      "Bullet's own contacts at one or two time steps each. It reports the angle of repose and "
      "the height of the centre heap measured from the final poses, the energy lost, the "
      "residual motion and the wall time per simulated second."};
  std::string outDir = ".";
  bool noPng = false, quick = false, all = false;
  double settle = 0.4, kn = 8e9, penKn = 0;
  PourDef pour;
  int grains = 1000;
  unsigned seed = 11;
  std::vector<std::string> only;
  app.add_option("--out-dir", outDir, "directory for demo_pile*.csv and demo_pile*.png")->capture_default_str();
  app.add_flag("--no-png", noPng, "do not run gnuplot");
  app.add_flag("--quick", quick, "100 grains, hopper radius 0.1 m, settle 0.3 s, one dt per method");
  app.add_flag("--all", all, "the full set of methods and time steps (longer)");
  app.add_option("--settle", settle, "simulated time after the last wave (s)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 100.0));
  app.add_option("--grains", grains, "number of hulls")->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_option("--hopper-radius", pour.hopperRadius, "release columns within this radius of the centre (m)")
      ->capture_default_str()
      ->check(CLI::Range(0.03, 0.5));
  app.add_option("--wave-period", pour.period, "time between waves (s)")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 1.0));
  app.add_option("--kn", kn, "volume model stiffness (power m = 2, N/m^5)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--pen-kn", penKn, "penalty per contact point (N/m) for both penetration methods; 0: from kn")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--seed", seed, "seed of the grains' shapes, poses and lattice jitter")->capture_default_str();
  app.add_option("--methods", only, "only these methods")
      ->check(CLI::IsMember({"volume", "penetration", "penetration_mpr", "bullet"}));
  app.footer(kFooter);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;  // --help: 0; bad arguments: 2
  }
  if (quick) {
    if (app.count("--grains") == 0) grains = 100;
    if (app.count("--hopper-radius") == 0) pour.hopperRadius = 0.1;
    if (app.count("--settle") == 0) settle = 0.3;
  }

  std::vector<Case> cases;
  auto want = [&](const std::string& m) {
    return only.empty() || std::find(only.begin(), only.end(), m) != only.end();
  };
  std::map<std::string, std::vector<double>> dts;
  if (quick) {
    dts = {{"volume", {1e-3}}, {"penetration", {1e-3}}, {"penetration_mpr", {1e-3}}, {"bullet", {1.0 / 240}}};
  } else if (all) {
    dts = {{"volume", {1e-3, 7e-4, 5e-4}},
           {"penetration", {1e-3}},
           {"penetration_mpr", {1e-3, 7e-4}},
           {"bullet", {1.0 / 60, 1.0 / 240, 1.0 / 360, 1e-3}}};
  } else {
    dts = {{"volume", {1e-3, 7e-4}}, {"penetration_mpr", {1e-3}}, {"bullet", {1.0 / 240, 1.0 / 360}}};
  }
  for (const std::string& m : demos::allMethods())
    if (want(m))
      for (double dt : dts[m]) cases.push_back({m, dt});

  const auto t0 = std::chrono::steady_clock::now();
  const Pile pile = makePile(grains, pour, seed);
  const double duration = pile.waves * pour.period + settle;
  std::cerr << kDemo << ": " << grains << " grains, " << fmtNum(pile.totalMass) << " kg, mean diameter "
            << fmtNum(pile.meanDiameter) << " m, mean face area " << fmtNum(pile.meanFaceArea) << " m^2, " << pile.columns.size()
            << " columns, " << pile.waves << " waves, " << fmtNum(duration) << " s per run\n";
  std::vector<Outcome> runs;
  bool failed = false;
  for (const Case& c : cases) {
    runs.push_back(runCase(pile, pour, c, kn, penKn, duration));
    const Outcome& o = runs.back();
    std::cerr << kDemo << ": " << o.label << ": " << o.status << ", " << fmtNum(o.wall) << " s wall, "
              << o.warnings.size() << " warning(s)\n";
    if (!o.error.empty()) {
      std::cerr << kDemo << ": " << o.label << ": " << o.error << "\n";
      failed = true;
    }
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const std::string base = std::string(kDemo);
  const std::string summaryCsv = demos::outputPath(outDir, base + ".csv");
  const std::string seriesCsv = demos::outputPath(outDir, base + "_series.csv");
  const std::string profileCsv = demos::outputPath(outDir, base + "_profile.csv");
  const std::string png = demos::outputPath(outDir, base + ".png");
  const std::string profilePng = demos::outputPath(outDir, base + "_profile.png");
  {
    demos::CsvFile f(summaryCsv,
                     "run,method,dt,grains,steps,sim_time,status,angle_deg,angle_quadrant_min,angle_quadrant_max,"
                     "fit_rings,height_m,runout_m,at_walls,final_kinetic_J,creep_mm,energy_change_J,dissipated_J,"
                     "ledger_error,critical_dt,dt_over_critical,max_overlap_ratio,max_contacts,wall_s,"
                     "wall_per_sim_s,cpu_per_sim_s,warnings");
    for (const Outcome& o : runs) {
      f.row(o.label, o.c.method, o.c.dt, grains, o.steps, o.simTime, o.status, o.fit.angleDeg, o.quadrantMin,
            o.quadrantMax, o.fit.rings, o.height, o.runout, o.atWalls, o.finalKinetic, o.creepMm, o.energyChange, o.dissipated,
            o.ledgerError, o.criticalDt, o.c.dt / o.criticalDt, o.maxOverlap, o.maxContacts, o.wall,
            o.wall / o.simTime, o.cpu / o.simTime, o.warnings.size());
    }
    demos::CsvFile g(seriesCsv, "run,method,dt,time,kinetic,energy_change,dissipated,contacts");
    for (const Outcome& o : runs)
      for (const Sample& s : o.series)
        g.row(o.label, o.c.method, o.c.dt, s.time, s.kinetic, s.energyChange, s.dissipated, s.contacts);
    demos::CsvFile p(profileCsv, "run,method,dt,r,h,grains,fit_h");
    for (const Outcome& o : runs) {
      for (const Ring& ring : o.profile) {
        const std::string fitH = ring.fitted && std::isfinite(o.fit.h0) ? fmtNum(o.fit.h0 + o.fit.slope * ring.r, 10)
                                                                        : std::string();
        p.row(o.label, o.c.method, o.c.dt, ring.r, ring.h, ring.grains, fitH);
      }
    }
  }
  if (!noPng) {
    if (!demos::runGnuplot(seriesChart(seriesCsv, png, runs, grains))) failed = true;
    if (!demos::runGnuplot(profileChart(profileCsv, profilePng, runs))) failed = true;
  }

  std::cout << "# demo_pile: " << grains << " hulls (" << fmtNum(pile.totalMass) << " kg, mean diameter "
            << fmtNum(100 * pile.meanDiameter) << " cm), " << fmtNum(duration) << " s per run, volume kn "
            << fmtNum(kn) << "\n\n"
            << "| run | angle of repose (deg) | quadrants (deg) | height (m) | runout (m) | at walls | final KE (J) | creep (mm) "
               "| E - E0 (J) | dissipated (J) | ledger error | dt / critical | wall s / sim s | CPU s / sim s | "
               "warnings |\n"
            << "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n";
  for (const Outcome& o : runs) {
    std::cout << "| " << o.label << (o.status == "ok" ? "" : " (" + o.status + ")") << " | "
              << fmtNum(o.fit.angleDeg) << " | " << fmtNum(o.quadrantMin) << " - " << fmtNum(o.quadrantMax) << " | "
              << fmtNum(o.height) << " | " << fmtNum(o.runout) << " | " << o.atWalls << " | " << fmtNum(o.finalKinetic, 2) << " | "
              << fmtNum(o.creepMm, 2) << " | " << fmtNum(o.energyChange) << " | " << fmtNum(o.dissipated) << " | "
              << fmtNum(o.ledgerError, 2) << " | " << fmtNum(o.c.dt / o.criticalDt, 2) << " | "
              << fmtNum(o.wall / o.simTime) << " | " << fmtNum(o.cpu / o.simTime) << " | " << o.warnings.size()
              << " |\n";
  }
  std::cout << "\nWarnings:\n";
  bool volumeWarned = false;
  for (const Outcome& o : runs) {
    for (const std::string& w : o.warnings) std::cout << "- " << o.label << ": " << w << "\n";
    if (o.c.method == "volume" && !o.warnings.empty()) volumeWarned = true;
  }
  std::cout << "\nTotal wall time " << fmtNum(total) << " s. Files: " << summaryCsv << ", " << seriesCsv << ", "
            << profileCsv << (noPng ? "" : ", " + png + ", " + profilePng) << "\n";

  json j;
  j["demo"] = kDemo;
  j["grains"] = grains;
  j["duration"] = duration;
  j["kn"] = kn;
  j["mass_kg"] = pile.totalMass;
  j["volume_warnings"] = volumeWarned;
  j["wall_seconds"] = total;
  j["runs"] = json::array();
  for (const Outcome& o : runs) {
    j["runs"].push_back(json{{"method", o.c.method},
                             {"dt", o.c.dt},
                             {"status", o.status},
                             {"angle_deg", numberOrNull(o.fit.angleDeg)},
                             {"angle_quadrant_min", numberOrNull(o.quadrantMin)},
                             {"angle_quadrant_max", numberOrNull(o.quadrantMax)},
                             {"height_m", numberOrNull(o.height)},
                             {"runout_m", numberOrNull(o.runout)},
                             {"at_walls", o.atWalls},
                             {"final_kinetic_J", numberOrNull(o.finalKinetic)},
                             {"creep_mm", numberOrNull(o.creepMm)},
                             {"energy_change_J", numberOrNull(o.energyChange)},
                             {"dissipated_J", numberOrNull(o.dissipated)},
                             {"ledger_error", numberOrNull(o.ledgerError)},
                             {"critical_dt", numberOrNull(o.criticalDt)},
                             {"wall_per_sim_s", numberOrNull(o.wall / o.simTime)},
                             {"cpu_per_sim_s", numberOrNull(o.cpu / o.simTime)},
                             {"warnings", o.warnings.size()}});
  }
  std::cout << j.dump() << "\n";
  return failed ? 1 : 0;
}
