// Convex polygons in their own body frame: the 2D shape the overlap kernel reads.
//
// Preconditions of makePolygon (each violation throws InvalidInput naming the input):
//   1. every coordinate is finite, |x| ≤ 1e50, and the extent is at least 1e-50 (kMaxLength,
//      kMinLength);
//   2. at least 3 vertices, counter-clockwise, strictly convex up to collinear vertices,
//      which are removed (relative tolerance 1e-12 of the size);
//   3. positive area;
//   4. at most kMaxPolygonVertices vertices.
#pragma once

#include <bullet_ext/math.h>

#include <string>
#include <vector>

namespace bullet_ext {

inline constexpr int kMaxPolygonVertices = 256;

struct ConvexPolygon {
  std::vector<Vec2> vertices;  // counter-clockwise
  std::vector<Vec2> normals;   // outward unit normal of edge i (vertices i -> i+1)
  std::vector<double> offsets; // n_i · x = offsets[i] on edge i
  double area = 0.0;
  Vec2 centroid = Vec2::Zero();
  Vec2 boundingCenter = Vec2::Zero();
  double boundingRadius = 0.0;
  double size = 0.0;           // largest vertex distance from the centroid

  int numVertices() const { return static_cast<int>(vertices.size()); }
};

ConvexPolygon makePolygon(const std::vector<Vec2>& vertices, const std::string& what = "polygon");
ConvexPolygon makeRectangle(const Vec2& halfExtents, const std::string& what = "rectangle");

}  // namespace bullet_ext
