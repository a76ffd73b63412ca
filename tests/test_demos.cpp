// The headless demos' command-line contract, as a smoke test: each demo's --help exits 0
// and explains its outputs; each demo's --quick run exits 0, writes the CSV it names, and
// ends its output with one JSON object of its figures. The figures themselves are
// measured by the full runs (scripts/charts.sh); here a demo that crashes, stops writing
// its data or breaks its output format fails.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "testing/scratch_files.h"

#ifndef DEMOS_BIN_DIR
#error "DEMOS_BIN_DIR must name the directory of the demo binaries"
#endif

namespace {

namespace fs = std::filesystem;
using bullet_ext::testing::quoted;
using bullet_ext::testing::readFile;
using bullet_ext::testing::scratchFile;

struct Output {
  int status = -1;
  std::string out;
};

Output run(const std::string& cmd) {
  const fs::path outFile = scratchFile("stdout");
  const int rc = std::system((cmd + " > " + quoted(outFile.string()) + " 2>/dev/null").c_str());
  Output r;
  r.status = (rc != -1 && WIFEXITED(rc)) ? WEXITSTATUS(rc) : -1;
  r.out = readFile(outFile);
  return r;
}

std::string binary(const std::string& demo) {
  // Demos live in demos/<dir>/<name>; the closed-path pair share one directory.
  const std::string dir = demo.rfind("demo_closed_path", 0) == 0 ? "demo_closed_path" : demo;
  return std::string(DEMOS_BIN_DIR) + "/" + dir + "/" + demo;
}

// The last non-empty line.
std::string lastLine(const std::string& text) {
  std::istringstream in(text);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return last;
}

class Demo : public ::testing::TestWithParam<std::string> {};

TEST_P(Demo, HelpExplainsOutputs) {
  const Output r = run(quoted(binary(GetParam())) + " --help");
  ASSERT_EQ(r.status, 0) << GetParam();
  EXPECT_NE(r.out.find("--out-dir"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--quick"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--no-png"), std::string::npos) << r.out;
}

TEST_P(Demo, QuickRunWritesItsCsvAndFigures) {
  const fs::path dir = scratchFile(GetParam());
  const Output r = run(quoted(binary(GetParam())) + " --quick --no-png --out-dir " + quoted(dir.string()));
  ASSERT_EQ(r.status, 0) << GetParam() << " printed:\n" << r.out;
  // The main CSV: a header and at least one data row.
  const fs::path csv = dir / (GetParam() + ".csv");
  ASSERT_TRUE(fs::exists(csv)) << csv;
  std::ifstream in(csv);
  std::string header, row;
  ASSERT_TRUE(std::getline(in, header));
  ASSERT_TRUE(std::getline(in, row)) << csv << " has no data row";
  EXPECT_NE(header.find(','), std::string::npos) << header;
  // The figures: the last line is one JSON object.
  const nlohmann::json figures = nlohmann::json::parse(lastLine(r.out), nullptr, false);
  ASSERT_FALSE(figures.is_discarded()) << "last line is not JSON: " << lastLine(r.out);
  EXPECT_TRUE(figures.is_object());
  EXPECT_FALSE(figures.empty());
  // No PNG was asked for.
  EXPECT_FALSE(fs::exists(dir / (GetParam() + ".png")));
}

INSTANTIATE_TEST_SUITE_P(Demos, Demo,
                         ::testing::Values("demo_closed_path_2d", "demo_closed_path_3d", "demo_corner_impact",
                                           "demo_normal_sweep", "demo_bounce", "demo_stack", "demo_pile",
                                           "demo_benchmark_scenes", "demo_pareto", "demo_stability"),
                         [](const ::testing::TestParamInfo<std::string>& p) { return p.param; });

}  // namespace
