// The 2D overlap kernel: clip each polygon's edges by the other's half-planes and integrate.
#include <bullet_ext/overlap2d.h>

#include <algorithm>
#include <cstdint>

#include "inside_rules.h"

namespace bullet_ext {
namespace {

// One bit per edge line of the other polygon: which lines a vertex lies outside of. W words
// hold 64 W lines; the kernel picks W = 1 when both polygons have at most 64 edges.
template <int W>
struct EdgeMask {
  uint64_t w[W];
  void clear() {
    for (uint64_t& x : w) x = 0;
  }
  bool test(int i) const { return (w[i >> 6] >> (i & 63)) & 1; }
  void merge(const EdgeMask& o) {
    for (int k = 0; k < W; ++k) w[k] |= o.w[k];
  }
};

struct Line {
  Vec2 n;
  double d;
  double signedDistance(const Vec2& x) const { return n.dot(x) - d; }
};

// Running sums over the segments of ∂O relative to a reference point on ∂O. A segment
// a -> b of a counter-clockwise boundary has area vector b_j n_j = (e_y, -e_x), e = b - a,
// and by Green's theorem contributes cross(a', b')/2 to the area and
// cross(a', b') (a' + b')/6 to the first moment of area.
struct SideSums {
  Vec2 S = Vec2::Zero();
  double M = 0.0;  // about ref
  double length = 0.0;
};

struct Integrator {
  bool haveRef = false;
  Vec2 ref = Vec2::Zero();
  double area = 0.0;
  Vec2 firstMoment = Vec2::Zero();

  void add(const Vec2& a, const Vec2& b, const Vec2& n, SideSums& side, bool withArea) {
    if (!haveRef) {
      ref = a;
      haveRef = true;
    }
    const Vec2 e = b - a;
    const Vec2 bn(e.y(), -e.x());
    const Vec2 a1 = a - ref, b1 = b - ref;
    side.S += bn;
    side.M += cross2(0.5 * (a1 + b1), bn);
    side.length += n.dot(bn);
    if (withArea) {
      const double c = cross2(a1, b1);
      area += 0.5 * c;
      firstMoment += c * (a1 + b1) / 6.0;
    }
  }
};

// The part of one edge of ∂O on one side, with the edge's normal; `cutStart` when its start
// was cut (a chain of ∂O on this side begins there), `cutEnd` when its end was.
struct Piece {
  Vec2 p0, p1;
  Vec2 n;
  bool cutStart, cutEnd;
};

// Clip the edges of P listed in `edges` (vertices in A's frame) by the lines of the other
// polygon that their endpoints lie outside of, into `pieces` (room for nv); returns how many.
template <int W, class Inside>
int clipEdges(const Vec2* verts, int nv, const Vec2* normals, const EdgeMask<W>& edges,
              const EdgeMask<W>* outside, const Line* lines, Inside inside, Piece* pieces) {
  int count = 0;
  for (int i = 0; i < nv; ++i) {
    if (!edges.test(i)) continue;
    const int j = (i + 1 == nv) ? 0 : i + 1;
    const Vec2& a = verts[i];
    const Vec2& b = verts[j];
    double t0 = 0.0, t1 = 1.0;
    bool empty = false;
    bool cutStart = false, cutEnd = false;
    for (int w = 0; w < W && !empty; ++w) {
      uint64_t bits = outside[i].w[w] | outside[j].w[w];
      while (bits) {
        const int k = (w << 6) + __builtin_ctzll(bits);
        bits &= bits - 1;
        const double da = lines[k].signedDistance(a);
        const double db = lines[k].signedDistance(b);
        const bool ia = inside(da), ib = inside(db);
        if (!ia && !ib) {
          empty = true;
          break;
        }
        if (ia && ib) continue;
        // At d = 0, or at the rule's threshold for a nearly parallel line (inside_rules.h).
        const double level = cutLevel(da, db, inside, [&](double& c, double& s2) {
          c = normals[i].dot(lines[k].n);
          const double s = cross2(normals[i], lines[k].n);
          s2 = s * s;
        });
        const double t = std::clamp((da - level) / (da - db), 0.0, 1.0);
        if (ia) {
          if (t < t1) t1 = t;
          cutEnd = true;
        } else {
          if (t > t0) t0 = t;
          cutStart = true;
        }
      }
    }
    if (empty || !(t1 > t0)) continue;
    pieces[count++] = {a + t0 * (b - a), a + t1 * (b - a), normals[i], cutStart, cutEnd};
  }
  return count;
}

// Integrate one side's pieces.
void integrate(const Piece* pieces, int count, Integrator& integ, SideSums& side, bool withArea) {
  for (int i = 0; i < count; ++i)
    integ.add(pieces[i].p0, pieces[i].p1, pieces[i].n, side, withArea);
}

// G_B's chains: how many, the entry of the last to begin (g) and the exit of the last to end (h).
int chainsOf(const Piece* pieces, int count, Vec2& g, Vec2& h) {
  int chains = 0;
  for (int i = 0; i < count; ++i) {
    if (pieces[i].cutStart) {
      ++chains;
      g = pieces[i].p0;
    }
    if (pieces[i].cutEnd) h = pieces[i].p1;
  }
  return chains;
}

// B's vertices and normals in A, both polygons' edge lines, and the outside masks, for
// polygons of at most N vertices.
template <int W, int N>
struct Frames {
  Vec2 vB[N];
  Vec2 nB[N];
  Line lB[N];
  Line lA[N];
  EdgeMask<W> outA[N];
  EdgeMask<W> outB[N];
  EdgeMask<W> edgesA, edgesB;  // the edges whose lines the other polygon crosses
};

template <int W, int N>
bool separatedOrFill(const ConvexPolygon& A, const ConvexPolygon& B, const Pose2& X_AB, double tol,
                     Frames<W, N>& fr) {
  const Vec2 c = X_AB * B.boundingCenter - A.boundingCenter;
  const double r = A.boundingRadius + B.boundingRadius;
  if (c.squaredNorm() >= r * r) return true;
  const int nA = A.numVertices(), nB = B.numVertices();
  for (int j = 0; j < nB; ++j) {
    fr.vB[j] = X_AB * B.vertices[j];
    fr.nB[j] = X_AB.R * B.normals[j];
    fr.lB[j] = {fr.nB[j], B.offsets[j] + fr.nB[j].dot(X_AB.p)};
    fr.outB[j].clear();
  }
  for (int i = 0; i < nA; ++i) {
    fr.lA[i] = {A.normals[i], A.offsets[i]};
    fr.outA[i].clear();
  }
  for (int i = 0; i < nA; ++i) {
    bool allOut = true;
    // Branch-free: which side a vertex is on does not predict well.
    const uint64_t bit = uint64_t{1} << (i & 63);
    for (int j = 0; j < nB; ++j) {
      const bool out = fr.lA[i].signedDistance(fr.vB[j]) >= -tol;
      fr.outB[j].w[i >> 6] |= out ? bit : 0;
      allOut = allOut && out;
    }
    if (allOut) return true;
  }
  for (int k = 0; k < nB; ++k) {
    bool allOut = true;
    const uint64_t bit = uint64_t{1} << (k & 63);
    for (int i = 0; i < nA; ++i) {
      const double d = fr.lB[k].signedDistance(A.vertices[i]);
      fr.outA[i].w[k >> 6] |= d > tol ? bit : 0;
      allOut = allOut && !(d < -tol);
    }
    if (allOut) return true;
  }
  // An edge whose line no vertex of the other polygon crosses cannot meet it (it lies on the
  // line, the other polygon strictly inside): only the edges in the masks' union are clipped.
  fr.edgesA.clear();
  fr.edgesB.clear();
  for (int j = 0; j < nB; ++j) fr.edgesA.merge(fr.outB[j]);
  for (int i = 0; i < nA; ++i) fr.edgesB.merge(fr.outA[i]);
  return false;
}

// One mask word when both polygons have at most 64 edges.
bool oneWord(const ConvexPolygon& A, const ConvexPolygon& B) {
  return std::max(A.numVertices(), B.numVertices()) <= 64;
}

template <int W, int N>
Overlap2 overlap2(const ConvexPolygon& A, const ConvexPolygon& B, const Pose2& X_AB,
                  const OverlapQuery2& query) {
  Overlap2 out;
  const double tol = kPlaneTolerance * std::max(A.size, B.size);
  Frames<W, N> fr;
  if (separatedOrFill(A, B, X_AB, tol, fr)) return out;

  Integrator integ;
  SideSums sideA, sideB;
  Piece piecesB[N];
  const int countB =
      clipEdges(fr.vB, B.numVertices(), fr.nB, fr.edgesB, fr.outB, fr.lA, InsideB{tol}, piecesB);
  Vec2 g = Vec2::Zero(), h = Vec2::Zero();
  const int chainsB = chainsOf(piecesB, countB, g, h);
  if (!query.area) {
    integrate(piecesB, countB, integ, sideB, false);
  } else {
    // G_B as one chain from g to h: G_A runs from h along A's boundary to g through A's
    // vertices inside B. With none, G_A is one segment on one edge line through g; with one,
    // v, it lies on the two lines through v. Either way the reference point r (g, or v) lies
    // on every line of G_A, whose segments then have cross(a - r, b - r) = 0 and add nothing
    // to the area and its first moment: G_B alone gives them. S_A = -S_B and M_A = -M_B by
    // closure (about any point), and G_A's length is |h - g|, or |h - v| + |v - g|.
    int inside = 0, v = -1;
    for (int i = 0; i < A.numVertices(); ++i) {
      bool in = true;
      for (int w = 0; w < W; ++w) in = in && fr.outA[i].w[w] == 0;
      if (in) {
        ++inside;
        v = i;
      }
    }
    if (chainsB == 1 && inside <= 1) {
      integ.ref = inside == 1 ? A.vertices[v] : g;
      integ.haveRef = true;
      integrate(piecesB, countB, integ, sideB, true);
      sideA.S = -sideB.S;
      sideA.M = -sideB.M;
      sideA.length = inside == 1 ? (h - integ.ref).norm() + (integ.ref - g).norm() : (h - g).norm();
    } else {
      Piece piecesA[N];
      const int countA = clipEdges(A.vertices.data(), A.numVertices(), A.normals.data(), fr.edgesA,
                                   fr.outA, fr.lB, InsideA{tol}, piecesA);
      integrate(piecesA, countA, integ, sideA, true);
      integrate(piecesB, countB, integ, sideB, true);
    }
  }

  if (query.area) {
    if (!(integ.area > kTouchingArea * std::min(A.area, B.area))) return out;
    out.area = integ.area;
    out.p_AC_A = integ.ref + integ.firstMoment / integ.area;
    out.S_A = sideA.S;
    out.M_A = cross2(integ.ref, sideA.S) + sideA.M;
    const double total = sideA.length + sideB.length;
    out.contained = sideA.length <= 1e-12 * total || sideB.length <= 1e-12 * total;
  } else {
    if (!(sideB.length > kTouchingArea * std::min(A.size, B.size))) return out;
  }
  out.overlapping = true;
  out.S_B = sideB.S;
  out.M_B = cross2(integ.ref, sideB.S) + sideB.M;
  out.length_A = sideA.length;
  out.length_B = sideB.length;
  out.chainsB = chainsB;
  if (chainsB == 1) {
    out.g_A = g;
    out.h_A = h;
  }
  if (!query.area) {
    out.S_A = -out.S_B;
    out.M_A = -out.M_B;
  }
  return out;
}

}  // namespace

bool provablySeparated2(const ConvexPolygon& A, const ConvexPolygon& B, const Pose2& X_AB) {
  const double tol = kPlaneTolerance * std::max(A.size, B.size);
  if (oneWord(A, B)) {
    Frames<1, 64> fr;
    return separatedOrFill(A, B, X_AB, tol, fr);
  }
  Frames<(kMaxPolygonVertices + 63) / 64, kMaxPolygonVertices> fr;
  return separatedOrFill(A, B, X_AB, tol, fr);
}

Overlap2 computeOverlap2(const ConvexPolygon& A, const ConvexPolygon& B, const Pose2& X_AB,
                         const OverlapQuery2& query) {
  // Scratch sized to the polygons: at most 8 vertices (boxes, most grains), 64 (one mask
  // word), or the capacity limit.
  constexpr int kMaxWords = (kMaxPolygonVertices + 63) / 64;
  const int n = std::max(A.numVertices(), B.numVertices());
  if (n <= 8) return overlap2<1, 8>(A, B, X_AB, query);
  return n <= 64 ? overlap2<1, 64>(A, B, X_AB, query)
                 : overlap2<kMaxWords, kMaxPolygonVertices>(A, B, X_AB, query);
}

}  // namespace bullet_ext
