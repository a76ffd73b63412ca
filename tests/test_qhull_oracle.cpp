// An independent oracle for the 3D overlap kernel.
//
// REFERENCE THAT DECIDES CORRECTNESS: qhull's halfspace intersection ('H'), not our kernel.
// For every seeded random pair the oracle rebuilds everything from the raw point clouds with
// qhull alone, never with bullet_ext:
//   1. the halfspaces of A (hull of A's points, A's frame) and of B (hull of B's points, moved
//      into A's frame by X_AB), from qhull's facet hyperplanes;
//   2. a strictly interior point of A ∩ B: the mean of the vertices of A ∩ B (every segment
//      between two points of one body clipped by the other body's halfspaces, Cyrus-Beck),
//      pushed towards the Chebyshev centre by a few hundred subgradient steps on the minimum
//      slack;
//   3. qhull's halfspace intersection from that point, whose dual facets give the vertices of
//      A ∩ B;
//   4. a second qhull run, 'Qt', on those vertices: volume and centroid of A ∩ B from the
//      triangulated hull (tetrahedra to an interior reference point), cross-checked against
//      qhull's own facet-area volume (qh_getarea, as 'FA').
// Our kernel (computeOverlap3) must agree with it: volume to 1e-9 relative, centroid to 1e-9
// relative to the bodies' size, for the pair as (A, B) and as (B, A). The poses come from
// testing::overlappingPose (which uses our kernel only to find a pose at a target overlap
// fraction; the oracle ignores how the pose was found). A qhull failure is a test failure
// that names the seed, never a crash.
#include <gtest/gtest.h>

#include "../bullet_ext/src/overlap3d_paths.h"
#include "testing/test_shapes.h"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#pragma GCC diagnostic ignored "-Wpedantic"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wunused-parameter"
extern "C" {
#include <libqhull_r/qhull_ra.h>
}
#pragma GCC diagnostic pop

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace {

using bullet_ext::ConvexPolyhedron;
using bullet_ext::Mat3;
using bullet_ext::Pose3;
using bullet_ext::Vec3;
namespace testing_ = bullet_ext::testing;

// The tolerances the brief asks for.
constexpr double kVolumeRelTol = 1e-9;
constexpr double kCentroidRelTol = 1e-9;  // relative to max(A.size, B.size)

// A halfspace in qhull's convention: n·x + offset <= 0, n a unit outward normal.
struct Halfspace {
  Vec3 n;
  double offset;
  double eval(const Vec3& x) const { return n.dot(x) + offset; }
};

// One qhull instance (reentrant API) that always frees its memory; errors go to a temporary
// file that is read back for the failure message.
class QhullRun {
 public:
  QhullRun() : err_(std::tmpfile()) { qh_zero(&qh_, err_); }
  ~QhullRun() {
    qh_freeqhull(&qh_, !qh_ALL);
    int curlong = 0, totlong = 0;
    qh_memfreeshort(&qh_, &curlong, &totlong);
    if (err_ != nullptr) std::fclose(err_);
  }
  QhullRun(const QhullRun&) = delete;
  QhullRun& operator=(const QhullRun&) = delete;

  // Runs qhull on `numPoints` points of `dim` coordinates; returns qhull's exit code (0 = ok).
  int run(int dim, std::vector<double>& coords, const std::string& command) {
    std::vector<char> cmd(command.begin(), command.end());
    cmd.push_back('\0');
    const int numPoints = static_cast<int>(coords.size()) / dim;
    return qh_new_qhull(&qh_, dim, numPoints, coords.data(), False, cmd.data(), nullptr, err_);
  }

  std::string errors() const {
    if (err_ == nullptr) return "(no error file)";
    std::string text;
    std::rewind(err_);
    char buffer[512];
    while (std::fgets(buffer, sizeof buffer, err_) != nullptr) text += buffer;
    return text.substr(0, 2000);
  }

  qhT* qh() { return &qh_; }

 private:
  qhT qh_;
  FILE* err_;
};

template <typename T>
std::vector<T*> setElements(setT* set) {
  std::vector<T*> out;
  if (set == nullptr) return out;
  for (int i = 0; set->e[i].p != nullptr; ++i) out.push_back(static_cast<T*>(set->e[i].p));
  return out;
}

std::vector<facetT*> facets(qhT* qh) {
  std::vector<facetT*> out;
  for (facetT* f = qh->facet_list; f != nullptr && f->next != nullptr; f = f->next) out.push_back(f);
  return out;
}

// The facet halfspaces of the convex hull of `points`, and qhull's volume of that hull.
bool hullHalfspaces(const std::vector<Vec3>& points, std::vector<Halfspace>* out, double* volume,
                    std::string* error) {
  std::vector<double> coords;
  for (const Vec3& p : points) coords.insert(coords.end(), {p.x(), p.y(), p.z()});
  QhullRun q;
  const int code = q.run(3, coords, "qhull");
  if (code != 0) {
    *error = "qhull (hull of points) exit code " + std::to_string(code) + ": " + q.errors();
    return false;
  }
  out->clear();
  for (facetT* f : facets(q.qh())) {
    out->push_back({Vec3(f->normal[0], f->normal[1], f->normal[2]), f->offset});
  }
  qh_getarea(q.qh(), q.qh()->facet_list);
  *volume = q.qh()->totvol;
  return true;
}

// B's halfspaces (in B) expressed in A, for x_A = X_AB * x_B.
std::vector<Halfspace> transformHalfspaces(const std::vector<Halfspace>& hs, const Pose3& X_AB) {
  std::vector<Halfspace> out;
  for (const Halfspace& h : hs) {
    const Vec3 n = X_AB.R * h.n;
    out.push_back({n, h.offset - n.dot(X_AB.p)});
  }
  return out;
}

double minSlack(const std::vector<Halfspace>& hs, const Vec3& x, int* argmin = nullptr) {
  double s = std::numeric_limits<double>::infinity();
  for (int i = 0; i < static_cast<int>(hs.size()); ++i) {
    const double si = -hs[i].eval(x);
    if (si < s) {
      s = si;
      if (argmin != nullptr) *argmin = i;
    }
  }
  return s;
}

// Clips the segment p-q by halfspaces (Cyrus-Beck); appends the surviving end points.
void clipSegment(const Vec3& p, const Vec3& q, const std::vector<Halfspace>& hs,
                 std::vector<Vec3>* out) {
  double t0 = 0.0, t1 = 1.0;
  for (const Halfspace& h : hs) {
    const double fp = h.eval(p), fq = h.eval(q);
    if (fp > 0.0 && fq > 0.0) return;
    if (fp > 0.0) t0 = std::max(t0, fp / (fp - fq));
    if (fq > 0.0) t1 = std::min(t1, fp / (fp - fq));
    if (t0 > t1) return;
  }
  out->push_back(p + t0 * (q - p));
  out->push_back(p + t1 * (q - p));
}

// A strictly interior point of the intersection of `hs` (A's and B's halfspaces together):
// the mean of points spanning A ∩ B, then subgradient ascent on the minimum slack.
bool interiorPoint(const std::vector<Vec3>& ptsA, const std::vector<Vec3>& ptsB_A,
                   const std::vector<Halfspace>& hsA, const std::vector<Halfspace>& hsB_A,
                   const std::vector<Halfspace>& all, Vec3* point, double* slack) {
  std::vector<Vec3> inO;
  for (size_t i = 0; i < ptsA.size(); ++i)
    for (size_t j = i; j < ptsA.size(); ++j) clipSegment(ptsA[i], ptsA[j], hsB_A, &inO);
  for (size_t i = 0; i < ptsB_A.size(); ++i)
    for (size_t j = i; j < ptsB_A.size(); ++j) clipSegment(ptsB_A[i], ptsB_A[j], hsA, &inO);
  if (inO.empty()) return false;
  Vec3 x = Vec3::Zero();
  for (const Vec3& p : inO) x += p;
  x /= static_cast<double>(inO.size());

  double best = minSlack(all, x);
  Vec3 bestX = x;
  double step = std::max(best, 0.0);
  for (int it = 0; it < 400 && step > 0.0; ++it) {
    int i = 0;
    minSlack(all, x, &i);
    x -= (step / (1.0 + 0.05 * it)) * all[i].n;  // away from the nearest plane
    const double s = minSlack(all, x);
    if (s > best) {
      best = s;
      bestX = x;
    } else {
      x = bestX;
      step *= 0.7;
    }
  }
  *point = bestX;
  *slack = best;
  return best > 0.0;
}

struct OracleResult {
  double volume = 0.0;     // from the triangulated hull, tetrahedra to the vertex mean
  double qhullVolume = 0.0;  // qh_getarea's volume of the same hull
  Vec3 centroid = Vec3::Zero();
  int numVertices = 0;
  double slack = 0.0;      // the interior point's minimum slack
};

// Volume and centroid of the intersection of the halfspaces, by qhull alone.
bool oracleIntersection(const std::vector<Halfspace>& all, const Vec3& feasible,
                        OracleResult* result, std::string* error) {
  std::vector<Vec3> vertices;
  {
    std::vector<double> coords;
    for (const Halfspace& h : all) coords.insert(coords.end(), {h.n.x(), h.n.y(), h.n.z(), h.offset});
    char cmd[160];
    std::snprintf(cmd, sizeof cmd, "qhull H%.17g,%.17g,%.17g", feasible.x(), feasible.y(),
                  feasible.z());
    QhullRun q;
    const int code = q.run(4, coords, cmd);
    if (code != 0) {
      *error = "qhull halfspace intersection exit code " + std::to_string(code) + ": " + q.errors();
      return false;
    }
    qhT* qh = q.qh();
    if (qh->feasible_point == nullptr) {
      *error = "qhull halfspace intersection: no feasible point";
      return false;
    }
    const Vec3 f(qh->feasible_point[0], qh->feasible_point[1], qh->feasible_point[2]);
    // Each facet of the dual hull is one vertex of the intersection (as qhull's 'Fp').
    for (facetT* facet : facets(qh)) {
      if (!(facet->offset < -qh->MINdenom)) {
        *error = "qhull halfspace intersection: unbounded or degenerate dual facet";
        return false;
      }
      const Vec3 n(facet->normal[0], facet->normal[1], facet->normal[2]);
      vertices.push_back(n / -facet->offset + f);
    }
  }
  if (vertices.size() < 4) {
    *error = "qhull halfspace intersection: fewer than 4 vertices";
    return false;
  }
  std::vector<double> coords;
  for (const Vec3& v : vertices) coords.insert(coords.end(), {v.x(), v.y(), v.z()});
  QhullRun q;
  const int code = q.run(3, coords, "qhull Qt");
  if (code != 0) {
    *error = "qhull (hull of the intersection) exit code " + std::to_string(code) + ": " + q.errors();
    return false;
  }
  Vec3 ref = Vec3::Zero();
  for (const Vec3& v : vertices) ref += v;
  ref /= static_cast<double>(vertices.size());
  double V = 0.0;
  Vec3 moment = Vec3::Zero();
  for (facetT* facet : facets(q.qh())) {
    const std::vector<vertexT*> fv = setElements<vertexT>(facet->vertices);
    if (fv.size() != 3) {
      *error = "qhull 'Qt' left a non-triangular facet";
      return false;
    }
    const Vec3 a(fv[0]->point[0], fv[0]->point[1], fv[0]->point[2]);
    const Vec3 b(fv[1]->point[0], fv[1]->point[1], fv[1]->point[2]);
    const Vec3 c(fv[2]->point[0], fv[2]->point[1], fv[2]->point[2]);
    // The reference point is interior, so every cone is positive whatever the orientation.
    const double v = std::abs((a - ref).dot((b - ref).cross(c - ref))) / 6.0;
    V += v;
    moment += v * (ref + a + b + c) / 4.0;
  }
  qh_getarea(q.qh(), q.qh()->facet_list);
  result->volume = V;
  result->qhullVolume = q.qh()->totvol;
  result->centroid = moment / V;
  result->numVertices = static_cast<int>(vertices.size());
  return true;
}

// One random pair, built from raw points so that qhull and bullet_ext start from the same data.
struct PairCase {
  int seed = 0;
  std::string kind;
  std::vector<Vec3> ptsA, ptsB;  // body frames
  ConvexPolyhedron A, B;
  Pose3 X_AB;
  double lo = 0.0, hi = 0.0;  // target overlap fraction of the smaller body
};

std::vector<Vec3> boxCorners(const Vec3& h) {
  std::vector<Vec3> c;
  for (int i = 0; i < 8; ++i)
    c.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  return c;
}

constexpr int kNumPairs = 560;
constexpr double kFractions[] = {1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.25, 0.5};
constexpr int kNumFractions = sizeof kFractions / sizeof kFractions[0];

PairCase makeCase(int seed) {
  std::mt19937 rng(static_cast<unsigned>(1000 + seed));
  std::uniform_int_distribution<int> npts(8, 30);
  std::uniform_real_distribution<double> radius(0.3, 1.3);
  PairCase c;
  c.seed = seed;
  const int kind = seed % 4;
  const auto hullPoints = [&] {
    const Vec3 radii(radius(rng), radius(rng), radius(rng));
    return testing_::randomHullPoints(rng, npts(rng), radii);
  };
  const auto boxPoints = [&](bool fixed) {
    const Vec3 h = fixed ? Vec3(1.0 / 3.0, 0.7, 1.3) : Vec3(radius(rng), radius(rng), radius(rng));
    return boxCorners(h);
  };
  switch (kind) {
    case 0: c.kind = "hull-hull"; c.ptsA = hullPoints(); c.ptsB = hullPoints(); break;
    case 1: c.kind = "box-hull"; c.ptsA = boxPoints(true); c.ptsB = hullPoints(); break;
    case 2: c.kind = "hull-box"; c.ptsA = hullPoints(); c.ptsB = boxPoints(false); break;
    default: c.kind = "box-box"; c.ptsA = boxPoints(seed % 8 == 3); c.ptsB = boxPoints(false); break;
  }
  c.A = bullet_ext::makeConvexHull(c.ptsA, "oracle A");
  c.B = bullet_ext::makeConvexHull(c.ptsB, "oracle B");
  const double f = kFractions[(seed / 4) % kNumFractions];
  c.lo = 0.7 * f;
  c.hi = f;
  c.X_AB = testing_::overlappingPose(rng, c.A, c.B, c.lo, c.hi);
  return c;
}

std::string describe(const PairCase& c) {
  std::ostringstream os;
  os.precision(17);
  os << "seed " << c.seed << " (" << c.kind << ", " << c.ptsA.size() << " and " << c.ptsB.size()
     << " points, target fraction [" << c.lo << ", " << c.hi << "]), X_AB.R = ["
     << c.X_AB.R.row(0) << "; " << c.X_AB.R.row(1) << "; " << c.X_AB.R.row(2) << "], X_AB.p = ["
     << c.X_AB.p.transpose() << "]";
  return os.str();
}

// The whole oracle for one pair; returns false with a message on any qhull failure.
bool runOracle(const PairCase& c, OracleResult* r, double* volA, double* volB, std::string* error) {
  std::vector<Halfspace> hsA, hsB;
  if (!hullHalfspaces(c.ptsA, &hsA, volA, error)) return false;
  if (!hullHalfspaces(c.ptsB, &hsB, volB, error)) return false;
  const std::vector<Halfspace> hsB_A = transformHalfspaces(hsB, c.X_AB);
  std::vector<Vec3> ptsB_A;
  for (const Vec3& p : c.ptsB) ptsB_A.push_back(c.X_AB * p);
  std::vector<Halfspace> all = hsA;
  all.insert(all.end(), hsB_A.begin(), hsB_A.end());
  Vec3 feasible;
  if (!interiorPoint(c.ptsA, ptsB_A, hsA, hsB_A, all, &feasible, &r->slack)) {
    *error = "no interior point of A ∩ B found (the pair does not overlap?)";
    return false;
  }
  return oracleIntersection(all, feasible, r, error);
}

// The oracle itself on cases with known answers, so that a broken oracle cannot pass.
TEST(QhullOracle, OracleReproducesKnownVolumes) {
  // Two axis-aligned boxes: the overlap is a box.
  {
    PairCase c;
    c.ptsA = boxCorners(Vec3(1.0, 0.5, 0.25));
    c.ptsB = boxCorners(Vec3(0.3, 0.7, 1.1));
    c.X_AB = Pose3(Mat3::Identity(), Vec3(0.9, 0.1, -0.2));
    OracleResult r;
    double vA = 0, vB = 0;
    std::string err;
    ASSERT_TRUE(runOracle(c, &r, &vA, &vB, &err)) << err;
    // x: [0.6, 1.0], y: [-0.5, 0.5], z: [-0.25, 0.25].
    EXPECT_NEAR(r.volume, 0.4 * 1.0 * 0.5, 1e-14);
    EXPECT_NEAR(r.qhullVolume, 0.2, 1e-14);
    EXPECT_NEAR((r.centroid - Vec3(0.8, 0.0, 0.0)).norm(), 0.0, 1e-14);
    EXPECT_NEAR(vA, 2.0 * 1.0 * 0.5, 1e-14);
  }
  // A cube corner cut off by a plane: B is a large box whose bottom face lies on the plane
  // x + y + z = 3 - t; its overlap with the cube [-1, 1]^3 is the tetrahedron at the corner
  // (1, 1, 1) with legs t: volume t^3 / 6, centroid (1, 1, 1) - (t / 4)(1, 1, 1).
  {
    const double t = 0.3;
    const Vec3 n = Vec3(1, 1, 1).normalized();
    const Mat3 R = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), n).toRotationMatrix();
    const double d = (3.0 - t) / std::sqrt(3.0);
    PairCase c;
    c.ptsA = boxCorners(Vec3(1.0, 1.0, 1.0));
    for (const Vec3& p : boxCorners(Vec3(5.0, 5.0, 5.0))) c.ptsB.push_back(R * (p + Vec3(0, 0, 5.0)) + d * n);
    c.X_AB = Pose3();
    OracleResult r;
    double vA = 0, vB = 0;
    std::string err;
    ASSERT_TRUE(runOracle(c, &r, &vA, &vB, &err)) << err;
    EXPECT_NEAR(r.volume, t * t * t / 6.0, 1e-14);
    EXPECT_NEAR((r.centroid - (Vec3(1, 1, 1) - (t / 4.0) * Vec3(1, 1, 1))).norm(), 0.0, 1e-13);
  }
}

// The main comparison: 560 seeded pairs, each as (A, B) and as (B, A).
TEST(QhullOracle, RandomPairsAgreeWithHalfspaceIntersection) {
  double maxVolErr = 0.0, maxCenErr = 0.0, maxCenErrOverlap = 0.0, maxQhullSelf = 0.0,
         maxBodyVolErr = 0.0;
  int maxVolSeed = -1, maxCenSeed = -1;
  double minFraction = 1.0, maxFraction = 0.0;
  double minSlackRel = 1.0;
  int compared = 0;
  long closureCalls = 0;
  for (int seed = 0; seed < kNumPairs; ++seed) {
    const PairCase c = makeCase(seed);
    SCOPED_TRACE(describe(c));
    OracleResult r;
    double vA = 0.0, vB = 0.0;
    std::string err;
    if (!runOracle(c, &r, &vA, &vB, &err)) {
      ADD_FAILURE() << "qhull oracle failed for " << describe(c) << ": " << err;
      continue;
    }
    // The bodies themselves: our hull builder's volume against qhull's.
    const double bodyErr = std::max(std::abs(c.A.volume - vA) / vA, std::abs(c.B.volume - vB) / vB);
    maxBodyVolErr = std::max(maxBodyVolErr, bodyErr);
    EXPECT_LE(bodyErr, kVolumeRelTol) << "body volumes: ours " << c.A.volume << ", " << c.B.volume
                                      << "; qhull " << vA << ", " << vB;
    // The oracle's two volume routes must agree among themselves.
    const double selfErr = std::abs(r.volume - r.qhullVolume) / r.volume;
    maxQhullSelf = std::max(maxQhullSelf, selfErr);
    EXPECT_LE(selfErr, 1e-11) << "oracle self-check: tetrahedra " << r.volume << " vs qh_getarea "
                              << r.qhullVolume;

    const double fraction = r.volume / std::min(vA, vB);
    minFraction = std::min(minFraction, fraction);
    // The pose helper hit its target window (as judged by the oracle's volume).
    EXPECT_TRUE(fraction >= c.lo * (1 - 1e-9) && fraction <= c.hi * (1 + 1e-9))
        << "oracle overlap fraction " << fraction;
    minSlackRel = std::min(minSlackRel, r.slack / std::cbrt(r.volume));
    maxFraction = std::max(maxFraction, fraction);
    const double size = std::max(c.A.size, c.B.size);
    const double overlapSize = std::cbrt(r.volume);

    const long closureBefore = bullet_ext::internal::smallOneSidedCount();
    const bullet_ext::Overlap3 ab = bullet_ext::computeOverlap3(c.A, c.B, c.X_AB);
    const Pose3 X_BA = c.X_AB.inverse();
    const bullet_ext::Overlap3 ba = bullet_ext::computeOverlap3(c.B, c.A, X_BA);
    closureCalls += bullet_ext::internal::smallOneSidedCount() - closureBefore;
    const Vec3 centroid_B = X_BA * r.centroid;
    std::ostringstream nums;
    nums.precision(17);
    nums << "qhull V = " << r.volume << ", centroid (in A) = [" << r.centroid.transpose()
         << "]; ours (A,B) V = " << ab.volume << ", centroid = [" << ab.p_AC_A.transpose()
         << "]; ours (B,A) V = " << ba.volume << ", centroid (in B) = [" << ba.p_AC_A.transpose()
         << "] vs qhull in B [" << centroid_B.transpose() << "]";
    EXPECT_TRUE(ab.overlapping) << nums.str();
    EXPECT_TRUE(ba.overlapping) << nums.str();

    const double volErr =
        std::max(std::abs(ab.volume - r.volume), std::abs(ba.volume - r.volume)) / r.volume;
    const double cenDist =
        std::max((ab.p_AC_A - r.centroid).norm(), (ba.p_AC_A - centroid_B).norm());
    EXPECT_LE(volErr, kVolumeRelTol) << nums.str();
    EXPECT_LE(cenDist / size, kCentroidRelTol) << nums.str();
    if (volErr > maxVolErr) {
      maxVolErr = volErr;
      maxVolSeed = seed;
    }
    if (cenDist / size > maxCenErr) {
      maxCenErr = cenDist / size;
      maxCenSeed = seed;
    }
    maxCenErrOverlap = std::max(maxCenErrOverlap, cenDist / overlapSize);
    ++compared;
  }
  EXPECT_EQ(compared, kNumPairs);
  // The sweep really covers shallow and deep overlaps (oracle's fractions, not ours).
  EXPECT_LT(minFraction, 2e-3);
  EXPECT_GT(maxFraction, 0.3);
  // The oracle decides the small bodies' closure path too: every body here is a hull (the
  // boxes given by their corners), and most calls take one side from closure (780 of 1120).
  EXPECT_GT(closureCalls, kNumPairs);
  RecordProperty("closure_calls",
                 std::to_string(closureCalls) + " of " + std::to_string(2 * compared));
  std::printf(
      "[ oracle   ] %d pairs x 2 orders: max volume rel. error %.3g (seed %d), max centroid error "
      "%.3g of body size (seed %d), %.3g of cbrt(V); body volumes %.3g; oracle self-check %.3g; "
      "overlap fractions %.3g .. %.3g; interior point slack >= %.3g of cbrt(V)\n",
      compared, maxVolErr, maxVolSeed, maxCenErr, maxCenSeed, maxCenErrOverlap, maxBodyVolErr,
      maxQhullSelf, minFraction, maxFraction, minSlackRel);
}

// Crossed right prisms (random convex sections of 5 to 12 vertices, long along their axes)
// take the crossed-prism path, which slices instead of clipping; qhull decides here too. The
// axes cross at random angles, B's section is turned about its axis, and B sits across the
// common normal at a depth of 1e-3 to 0.5 of its section's reach.
TEST(QhullOracle, CrossedPrismsAgreeWithHalfspaceIntersection) {
  std::mt19937 rng(4242);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const auto prism = [&](double halfLength) {
    const int n = 5 + static_cast<int>(8 * u(rng));
    const double rx = 0.2 + 0.3 * u(rng), ry = 0.2 + 0.3 * u(rng);
    std::vector<Vec3> pts;
    for (int i = 0; i < n; ++i) {
      const double t = 2 * M_PI * (i + 0.4 * u(rng)) / n;
      for (const double z : {-halfLength, halfLength})
        pts.emplace_back(rx * std::cos(t), ry * std::sin(t), z);
    }
    return pts;
  };
  int taken = 0, compared = 0;
  double maxVolErr = 0.0;
  for (int trial = 0; trial < 60; ++trial) {
    PairCase c;
    c.seed = trial;
    c.kind = "prism-prism";
    c.ptsA = prism(1.5);
    c.ptsB = prism(1.2);
    c.A = bullet_ext::makeConvexHull(c.ptsA, "prism A");
    c.B = bullet_ext::makeConvexHull(c.ptsB, "prism B");
    ASSERT_EQ(c.A.numPrismAxes, 1);
    ASSERT_EQ(c.B.numPrismAxes, 1);
    // B's axis at angle θ to A's (z) about the common normal n, turned about its own axis.
    const Vec3 n = Vec3(std::cos(2 * M_PI * u(rng)), std::sin(2 * M_PI * u(rng)), 0).normalized();
    const double theta = 0.3 + (M_PI - 0.6) * u(rng);
    const Mat3 R = testing_::rotationAbout(n, theta) *
                   testing_::rotationAbout(Vec3::UnitZ(), 2 * M_PI * u(rng));
    double topA = -1e300, botB = 1e300, reachB = 0.0;
    for (const Vec3& v : c.ptsA) topA = std::max(topA, n.dot(v));
    for (const Vec3& v : c.ptsB) {
      botB = std::min(botB, n.dot(R * v));
      reachB = std::max(reachB, std::hypot(v.x(), v.y()));
    }
    const double depth = std::pow(10.0, -3.0 + 2.7 * u(rng)) * reachB;
    c.X_AB = Pose3(R, (topA - botB - depth) * n + Vec3(0, 0, 0.2 * (u(rng) - 0.5)));
    SCOPED_TRACE(describe(c));
    OracleResult r;
    double vA = 0.0, vB = 0.0;
    std::string err;
    ASSERT_TRUE(runOracle(c, &r, &vA, &vB, &err)) << err;
    const long before = bullet_ext::internal::crossedPrismCount();
    const bullet_ext::Overlap3 ab = bullet_ext::computeOverlap3(c.A, c.B, c.X_AB);
    const bullet_ext::Overlap3 ba = bullet_ext::computeOverlap3(c.B, c.A, c.X_AB.inverse());
    taken += static_cast<int>(bullet_ext::internal::crossedPrismCount() - before);
    const double volErr =
        std::max(std::abs(ab.volume - r.volume), std::abs(ba.volume - r.volume)) / r.volume;
    const double cenErr = std::max((ab.p_AC_A - r.centroid).norm(),
                                   (ba.p_AC_A - c.X_AB.inverse() * r.centroid).norm());
    EXPECT_LE(volErr, kVolumeRelTol);
    EXPECT_LE(cenErr / std::max(c.A.size, c.B.size), kCentroidRelTol);
    maxVolErr = std::max(maxVolErr, volErr);
    ++compared;
  }
  EXPECT_EQ(compared, 60);
  // Nearly every call took the path (all 120 when recorded; a pair with O near a cap would not).
  EXPECT_GT(taken, 100);
  RecordProperty("crossed_prism_calls", std::to_string(taken) + " of " + std::to_string(2 * compared));
  char text[32];
  std::snprintf(text, sizeof text, "%.2e", maxVolErr);
  RecordProperty("max_volume_rel_error", text);
}

}  // namespace
