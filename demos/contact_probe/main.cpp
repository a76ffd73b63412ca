// contact_probe: the energy-conserving overlap contact model (Feng, Han & Owen 2012) on
// pairs of convex bodies read from a JSON case file; one JSON line per case on stdout.
#include <CLI/CLI.hpp>
#include <iostream>
#include <string>

#include "json_text.h"
#include "probe.h"

#ifndef CONTACT_PROBE_VERSION
#define CONTACT_PROBE_VERSION "unknown"
#endif

namespace {

constexpr const char* kFooter = R"(INPUT
  A JSON object (the file, or standard input for "-"):
    {"potential": {"model": "linear" | "hertz" | "power", "kn": 1.0, "m": 2.0,
                   "measure": "volume" | "penetration"},
     "cases": [{"id": "c1", "a": BODY, "b": BODY}, ...]}
  "potential" and each of its fields are optional (defaults: power, kn = 1, m = 2, volume;
  m is used by "power" only). phi(V) = kn V (linear), (2/3) kn V^1.5 (hertz), kn V^m / m
  (power), V the overlap volume (3D) or area (2D). With "measure": "penetration" (paper
  section 3, sphere and disk pairs only; any other pair is an error) the measure is the
  depth d = r_a + r_b - |x_a - x_b| and the force kn d (linear), kn d^1.5 (hertz) or
  kn d^(m-1) (power, m >= 2) along the centres; the answer adds "depth" (volume and
  centroid stay the lens's, the contact point is the middle of the depth). "id" is a string
  or a number; when absent the case's 0-based index is used.
  3D BODY: {"shape": "hull", "vertices": [[x,y,z], ...], "position": [x,y,z],
            "orientation": [qx,qy,qz,qw]}
        or {"shape": "box", "half_extents": [hx,hy,hz], "position": ..., "orientation": ...}
        or {"shape": "sphere", "radius": r, ...} (exact)
        or {"shape": "cylinder" | "capsule" | "cone", "radius": r, "half_height": h, ...}
           (axis along the local z; the cone's apex at z = +h, its base at z = -h)
        or {"shape": "ellipsoid", "radii": [a,b,c], ...}
     Cylinders, capsules, cones and ellipsoids are tessellated once, to the body's optional
     "tolerance" (the largest surface error relative to the size; 0 or absent: automatic,
     for about 1 % force error at an overlap depth of 5 % of the size); the answer then
     has "resolution": {"a"|"b": {"segments", "rings", "faces", "vertices", "tolerance"}}.
  2D BODY: {"shape": "polygon", "vertices": [[x,y], ...], "position": [x,y], "angle": rad}
        or {"shape": "disk", "radius": r, "position": [x,y]} (exact)
  Vertices are in the body frame; a world point is position + R(q) local, with q a unit
  quaternion in Bullet's order (x, y, z, w) (the angle turns counter-clockwise in 2D).
  position defaults to zero, orientation to identity, angle to 0. A hull is the convex hull
  of at least 4 non-coplanar points; a polygon's vertices must be convex and
  counter-clockwise. Both bodies of a case are polygons (2D) or neither (3D). Sizes
  (radii, half heights, half extents) and coordinates lie within [1e-50, 1e50].

OUTPUT
  JSON Lines on stdout: one object per case, in input order, doubles to full precision.
  3D: {"id", "volume", "centroid": [x,y,z], "force_on_a": [3], "torque_on_a": [3],
       "contact_point": [3], "normal": [3], "potential_energy"}
  2D: the same with "area" for "volume", 2-vectors and a scalar "torque_on_a".
  World frame throughout. force_on_a = phi'(V) S_B, S_B the area vector of the part of B's
  surface inside A: it pushes A out of B (B gets the opposite force on the same line of
  action). torque_on_a is about A's position (its reference point, the centre of mass in a
  simulation). normal is the unit force direction; contact_point is where the line of action meets the plane through the
  overlap's centroid with that normal (2D corner contacts: the chord's midpoint).
  Separated bodies: volume 0, zero force and torque, null centroid, contact_point, normal.
  One body wholly inside the other: volume and centroid, zero force and torque, null point
  and normal, and "contained": true (the model gives no restoring force there).
  A case may carry "warnings": a list of strings (unknown keys, ignored points, ...).
  A case with bad input answers {"id", "error": "cases[i].a.orientation: ..."}, naming the
  field, and the run goes on.

EXIT STATUS
  0  every case answered;  1  at least one case has an "error";
  2  the file cannot be read, is not valid JSON (stderr gives line and column), its top
     level is malformed (no "cases" array) or its potential is bad; or a usage error.)";

// The whole of a stream; false (errno set) when reading failed.
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"contact_probe " CONTACT_PROBE_VERSION
               ": forces, torques, contact points and energies of the energy-conserving overlap "
               "contact model (Feng, Han & Owen 2012) for pairs of convex bodies."};
  std::string input;
  app.add_option("input", input, "case file (JSON), or - for standard input")->required();
  app.set_version_flag("--version", "contact_probe " CONTACT_PROBE_VERSION);
  app.footer(kFooter);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? contact_probe::kExitOk : contact_probe::kExitFileError;
  }

  std::string text, error;
  const std::string source = input == "-" ? "<stdin>" : input;
  if (!contact_probe::readInput(input, text, error)) {
    std::cerr << "contact_probe: " << error << '\n';
    return contact_probe::kExitFileError;
  }
  return contact_probe::runText(text, source, std::cout, std::cerr);
}
