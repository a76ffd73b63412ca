#include "testing/scratch_files.h"

#include <unistd.h>

#include <fstream>
#include <sstream>

namespace bullet_ext::testing {
namespace fs = std::filesystem;
namespace {
struct ScratchDir {
  fs::path path;
  ScratchDir() : path(fs::temp_directory_path() / ("bullet_ext_test_" + std::to_string(::getpid()))) {
    fs::create_directories(path);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
};
}  // namespace

const fs::path& scratchDir() {
  static const ScratchDir dir;
  return dir.path;
}

fs::path scratchFile(const std::string& stem) {
  static int counter = 0;
  return scratchDir() / (stem + "_" + std::to_string(++counter));
}

std::string readFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void writeFile(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace bullet_ext::testing
