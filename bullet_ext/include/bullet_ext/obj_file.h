// Wavefront OBJ meshes: the `v` and `f` lines of a file as a TriangleMesh.
//
// Read: `v x y z [w]` adds a vertex (w ignored); `f a b c ...` adds a polygon, fanned into
// triangles (a b c), (a c d), ... from its first vertex. A face vertex is `i`, `i/t`, `i//n`
// or `i/t/n`; only the position index i is read: 1-based, or negative to count back from the
// last vertex defined so far (-1 is the latest). Blank lines, `#` comments and every other
// statement (vt, vn, o, g, s, usemtl, mtllib, l, p, ...) are skipped. Vertices are not
// welded: a file that repeats shared vertices needs weldVertices (mesh_solid.h).
//
// Errors throw InvalidInput as "file:line: problem": a file that cannot be opened, a `v` line
// without three finite numbers, a face with fewer than three vertices, an index that is 0,
// not a number, or names no vertex defined so far.
#pragma once

#include <bullet_ext/mesh_solid.h>

#include <istream>
#include <string>

namespace bullet_ext {

// The mesh of the OBJ file at `path`.
TriangleMesh readObjFile(const std::string& path);

// The mesh of OBJ text read from `in`; `name` stands for the file in error messages.
TriangleMesh parseObj(std::istream& in, const std::string& name);

// Writes `mesh` as OBJ (`v` and `f` lines, 1-based, full precision). Throws InvalidInput
// when the file cannot be written.
void writeObjFile(const std::string& path, const TriangleMesh& mesh);

}  // namespace bullet_ext
