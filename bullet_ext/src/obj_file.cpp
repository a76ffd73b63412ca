// Reading and writing the v/f subset of Wavefront OBJ (obj_file.h).
#include <bullet_ext/obj_file.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace bullet_ext {
namespace {

[[noreturn]] void fail(const std::string& name, int line, const std::string& problem) {
  throw InvalidInput(name + ":" + std::to_string(line) + ": " + problem);
}

// The position index of one face vertex token ("i", "i/t", "i//n", "i/t/n"), 0-based.
int faceIndex(const std::string& token, int numVertices, const std::string& name, int line) {
  const std::string head = token.substr(0, token.find('/'));
  errno = 0;
  char* end = nullptr;
  const long i = std::strtol(head.c_str(), &end, 10);
  if (head.empty() || *end != '\0' || errno == ERANGE) {
    fail(name, line, "face vertex '" + token + "' is not an index");
  }
  if (i == 0) fail(name, line, "face vertex index 0 (OBJ indices start at 1)");
  const long k = i > 0 ? i - 1 : numVertices + i;
  if (k < 0 || k >= numVertices) {
    fail(name, line,
         "face vertex index " + head + " names no vertex (" + std::to_string(numVertices) +
             " defined so far)");
  }
  return static_cast<int>(k);
}

}  // namespace

TriangleMesh parseObj(std::istream& in, const std::string& name) {
  TriangleMesh mesh;
  std::string text;
  int line = 0;
  std::vector<int> poly;
  while (std::getline(in, text)) {
    ++line;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    std::istringstream s(text);
    std::string key;
    if (!(s >> key) || key[0] == '#') continue;
    if (key == "v") {
      // Three coordinates, each a finite number.
      Vec3 p;
      for (int k = 0; k < 3; ++k) {
        std::string tok;
        if (!(s >> tok)) fail(name, line, "vertex needs three coordinates");
        char* end = nullptr;
        p[k] = std::strtod(tok.c_str(), &end);
        if (*end != '\0') fail(name, line, "vertex coordinate '" + tok + "' is not a number");
        if (!std::isfinite(p[k])) fail(name, line, "vertex coordinate '" + tok + "' is not finite");
      }
      mesh.vertices.push_back(p);
    } else if (key == "f") {
      // A polygon, fanned from its first vertex.
      poly.clear();
      std::string tok;
      const int nv = static_cast<int>(mesh.vertices.size());
      while (s >> tok) poly.push_back(faceIndex(tok, nv, name, line));
      if (poly.size() < 3) {
        fail(name, line, "face has " + std::to_string(poly.size()) + " vertices (at least 3)");
      }
      for (size_t i = 1; i + 1 < poly.size(); ++i)
        mesh.triangles.push_back({poly[0], poly[i], poly[i + 1]});
    }
  }
  if (in.bad()) fail(name, line, "read error");
  return mesh;
}

TriangleMesh readObjFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InvalidInput(path + ":0: cannot open the file");
  return parseObj(in, path);
}

void writeObjFile(const std::string& path, const TriangleMesh& mesh) {
  std::ofstream out(path);
  if (!out) throw InvalidInput(path + ": cannot open the file for writing");
  out.precision(17);
  for (const Vec3& v : mesh.vertices) out << "v " << v.x() << " " << v.y() << " " << v.z() << "\n";
  for (const auto& t : mesh.triangles)
    out << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
  if (!out) throw InvalidInput(path + ": write error");
}

}  // namespace bullet_ext
