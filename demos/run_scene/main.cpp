// run_scene: a rigid-body scene from a JSON file in a Bullet world, with the overlap-volume
// contact model (Feng, Han & Owen 2012), the penetration penalty or Bullet's own contacts;
// the energy ledger as a CSV series and a JSON summary on stdout.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <string>

#include "json_text.h"
#include "runner.h"
#include "scene.h"

#ifndef RUN_SCENE_VERSION
#define RUN_SCENE_VERSION "unknown"
#endif

namespace {

constexpr const char* kFooter = R"(SCENE FILE (JSON; "-" reads standard input)
  {"dimension": 3, "dt": 1e-4, "steps": 20000, "substeps": 1, "output_every": 10,
   "gravity": [0, 0, -9.81], "sleeping": true,
   "contact": {"method": "volume", "potential": {"model": "power", "kn": 6e8, "m": 2},
               "restitution": 1.0, "friction": 0.0, "patch_damping": true,
               "tangential_stiffness_ratio": 0.2857, "safe_time_step_fraction": 0.3,
               "tessellation_tolerance": 0, "patches": {"depth": 0.01, "half_angle": 0, "gap": 0},
               "penetration": {"kn": 1e7, "exponent": 1}},
   "bodies": [BODY, ...]}
  Every field but "bodies" is optional; the defaults are those shown, except kn = 1e9,
  steps = 10000 and, in 2D, gravity [0, -9.81]. substeps > 1 steps Bullet with
  stepSimulation(substeps*dt, substeps, dt): "steps" still counts steps of dt.
  "sleeping": false keeps every body awake (Bullet's deactivation is on by default).
  contact.method: "volume" (the overlap-volume model), "penetration" (a penalty
  kn d^exponent at Bullet's contact points), "penetration_mpr" (the same penalty at the
  one point per pair of libccd's MPR), "bullet" (Bullet's own contacts and impulse
  solver, untouched; restitution and friction become the bodies' Bullet values, which
  Bullet multiplies per pair). potential: phi(V) = kn V (linear), (2/3) kn V^1.5 (hertz),
  kn V^m / m (power); V the overlap volume (3D) or area (2D).
  restitution in [0, 1] (a dashpot; 1 is elastic), friction >= 0 (Coulomb with a
  tangential spring of tangential_stiffness_ratio times the normal stiffness).
  tessellation_tolerance in [0, 0.5): cylinders, capsules, cones and ellipsoids are
  tessellated once for the volume model and penetration_mpr (spheres stay exact): the
  largest distance between the surface and its polyhedron, relative to the shape's size;
  0 chooses it from the expected overlap depth.
  patches (off unless given): each pair of those shapes gets its own polyhedra, refined
  about the direction of the other body, when the pair comes within "gap" (relative to
  the smaller size; 0: four times the pair's coarse tolerances) without overlapping, and
  the coarse ones back when it is farther apart again; the switches happen at zero
  overlap only, so they do no work. depth: the expected overlap depth in the patch,
  relative to the size (sets the patch's tolerance); half_angle: the patch's half angle
  in radians (0: from depth and the curvature).

  3D BODY (fields as in contact_probe; vertices and children in the body frame):
    {"id": "a", "shape": "box", "half_extents": [hx, hy, hz], "mass": 1.0,
     "position": [x, y, z], "orientation": [qx, qy, qz, qw],
     "linear_velocity": [vx, vy, vz], "angular_velocity": [wx, wy, wz],
     "material": {"friction": 0.5, "restitution": 0.8}, "margin": 0.002}
    {"shape": "hull", "vertices": [[x, y, z], ...], ...}      the convex hull of the points
    {"shape": "compound", "children": [{"shape": "box" | "hull", "half_extents" | "vertices",
                                        "position": ..., "orientation": ...}, ...], ...}
    {"shape": "plane", "normal": [nx, ny, nz], "constant": c}  the solid normal·x <= c
    {"shape": "sphere", "radius": r, ...}
    {"shape": "cylinder" | "capsule" | "cone", "radius": r, "half_height": h, ...}  axis z
    {"shape": "ellipsoid", "radii": [a, b, c], ...}
    {"shape": "mesh", "file": "terrain.obj"}   static: the solid a closed OBJ mesh bounds
                                               (or the region below a height-field OBJ),
                                               the file relative to the scene file
    {"shape": "heightfield", "heights": [[z, ...], ...], "spacing": [dx, dy]}  static:
                                               the region below the surface, rows along y,
                                               the grid centred on the body origin
  2D BODY ("dimension": 2; the scene lies in the plane z = 0):
    {"shape": "polygon", "vertices": [[x, y], ...] (counter-clockwise, convex),
     "position": [x, y], "angle": rad, "linear_velocity": [vx, vy],
     "angular_velocity": wz, "mass": ..., "material": ...}
  A 2D polygon is a btConvex2dShape over a btConvexHullShape at z = 0, with linear factor
  (1, 1, 0) and angular factor (0, 0, 1); the ground is a static polygon (no 2D plane).
  "mass" (kg) is required except for planes; mass 0, and every plane, is static. The
  orientation is a unit quaternion in Bullet's order (x, y, z, w), norm 1 within 1e-6.
  position defaults to zero, orientation to identity, velocities to zero, id to the
  body's index. material values replace the contact's for that body (volume and
  penetration: the pair takes sqrt(mu_A mu_B) and min(e_A, e_B)).
  Mass properties are exact for a uniform density: a box's from Bullet, a hull's from its
  tetrahedra, a compound's from its children (equal density; children must not overlap:
  an overlap is counted twice), a polygon's as a lamina. Bullet's body sits at the centre
  of mass along the principal axes; positions and linear velocities in and out are those
  of the body frame's origin (the frame the vertices are given in), angular velocities
  are in the world frame. "margin" is Bullet's collision margin (bullet and penetration
  methods; the volume model ignores it), 0 or more: by default 1% of the piece's smallest
  bounding-box extent, at most 0.04 m. Unknown keys are ignored with a warning.

OUTPUT
  --out FILE: the energy-ledger series as CSV, one row every output_every steps plus the
  last step. Columns: step,time,kinetic,potential_gravity,potential_contact,dissipated,
  total,contacts,px,py,pz,Lx,Ly,Lz,dissipated_damping,dissipated_friction,
  max_overlap_ratio,critical_dt. A row describes the state after `step` steps (time =
  step*dt); potential_gravity = -sum m g·x; total = kinetic + potentials + dissipated.
  p is the total linear momentum, L the angular momentum about the world origin (orbital
  and spin). volume and penetration: energies, contacts (active pairs), overlap ratio and
  critical_dt come from the contact world's ledger (in a row without contact critical_dt
  is 0, "none"; the overlap ratio is 0 for the penetration methods and bullet, which
  compute no overlap volume: the summary gives null for both). bullet: kinetic and potential_gravity
  are computed here, potential_contact = dissipated = 0 (Bullet reports none: its losses
  show in total), contacts = manifolds with points.
  stdout: the last line is a JSON summary: {"method", "dimension", "steps", "dt",
  "substeps", "sim_time", "wall_seconds", "cpu_seconds", "steps_per_second", "energy_initial",
  "energy_final", "max_rel_energy_error" (max |total - initial| / |initial| over every
  step; null when the initial energy is 0), "max_abs_energy_error" (max |total - initial|,
  J), "critical_dt" (the smallest seen; null without contact or for bullet),
  "max_overlap_ratio" (largest V / min(V_A, V_B) of volume-model pairs; null for the
  penetration methods and bullet, which compute no overlap volume), "max_contacts",
  "status", "warnings": [...],
  "bodies": [{"id", "position", "orientation", "linear_velocity", "angular_velocity",
  "static", "angle" (2D)}]} at the end. Numbers that are not finite are null.
  warnings: the scene's (unknown keys, ...), the contact world's, "dt X exceeds F × the
  critical time step Z" (dt above safe_time_step_fraction of the critical step at some
  step; the worst is reported), bodies wholly inside another, an overlap above 0.1 of the
  smaller body's volume (the deepest is reported), and a blow-up.
  stderr: errors, warnings and, on a terminal and without --quiet, progress every ~2 s.

EXIT STATUS
  0  the run finished;
  2  bad command line, unreadable file, invalid JSON (stderr gives line and column) or a
     bad scene (stderr names the field, e.g. bodies[2].half_extents: expected ...);
  3  the run blew up: a body's state became NaN or Inf, or Bullet removed a body whose
     bounding box overflowed; the run stops and the summary is still printed.)";

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"run_scene " RUN_SCENE_VERSION
               ": runs a rigid-body scene in Bullet with the energy-conserving overlap-volume "
               "contact model (Feng, Han & Owen 2012), a penetration penalty or Bullet's own "
               "contacts, and reports the energy ledger."};
  std::string input, method, csv;
  double dt = 0.0;
  long long steps = 0;
  bool quiet = false;
  app.add_option("scene", input, "scene file (JSON), or - for standard input")->required();
  app.add_option("--method", method, "contact method, overriding the file's contact.method")
      ->check(CLI::IsMember({"volume", "bullet", "penetration", "penetration_mpr"}));
  app.add_option("--out", csv, "write the energy-ledger series to this CSV file");
  app.add_option("--dt", dt, "time step in seconds, overriding the file's dt")
      ->check(CLI::PositiveNumber);
  app.add_option("--steps", steps, "number of steps of dt, overriding the file's steps")
      ->check(CLI::Range(1LL, 1000000000000LL));
  app.add_flag("-q,--quiet", quiet, "no progress and no warnings on stderr");
  app.set_version_flag("--version", "run_scene " RUN_SCENE_VERSION);
  app.footer(kFooter);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? run_scene::kExitOk : run_scene::kExitBadScene;
  }

  std::string text, error;
  const std::string source = input == "-" ? "<stdin>" : input;
  if (!contact_probe::readInput(input, text, error)) {
    std::cerr << "run_scene: " << error << '\n';
    return run_scene::kExitBadScene;
  }

  const contact_probe::JsonParseResult parsed = contact_probe::parseJson(text);
  if (!parsed.ok) {
    std::cerr << "run_scene: " << source << ": invalid JSON at line " << parsed.where.line
              << ", column " << parsed.where.column << ": " << parsed.message << '\n';
    return run_scene::kExitBadScene;
  }
  run_scene::Scene scene;
  try {
    // Mesh files are named relative to the scene file.
    const std::string baseDir =
        input == "-" ? std::string(".") : std::filesystem::path(input).parent_path().string();
    scene = run_scene::parseScene(parsed.value, baseDir.empty() ? "." : baseDir);
    if (!method.empty()) scene.contact.method = run_scene::parseMethod(method, "--method");
  } catch (const std::exception& e) {
    std::cerr << "run_scene: " << source << ": " << e.what() << '\n';
    return run_scene::kExitBadScene;
  }
  if (dt > 0) scene.dt = dt;
  if (steps > 0) scene.steps = steps;

  run_scene::RunOptions opt;
  opt.source = source;
  opt.csvPath = csv;
  opt.quiet = quiet;
  opt.progress = !quiet && ::isatty(STDERR_FILENO) != 0;
  return run_scene::runScene(scene, opt, std::cout, std::cerr);
}
