// Charts for the headless demos: a gnuplot script piped to gnuplot (Debian gnuplot-nox).
#pragma once

#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

namespace demos {

// Runs `script` through gnuplot; false (with the reason on stderr) when gnuplot is missing or
// fails, in which case the script is printed so that it can be run by hand.
inline bool runGnuplot(const std::string& script) {
  FILE* gp = popen("gnuplot", "w");
  if (!gp) {
    std::cerr << "gnuplot not found (Debian package gnuplot-nox)\n";
    return false;
  }
  std::fputs(script.c_str(), gp);
  if (pclose(gp) != 0) {
    std::cerr << "gnuplot failed on this script:\n" << script;
    return false;
  }
  return true;
}

// A plot command: CSV columns first, first + 1, ... against column 1, one line each with its
// title (in double quotes); the second line is dashed.
inline std::string plotColumns(const std::string& csvPath, int first,
                               const std::vector<std::string>& titles) {
  std::string cmd = "plot '" + csvPath + "'";
  for (std::size_t i = 0; i < titles.size(); ++i) {
    if (i > 0) cmd += ", \\\n  ''";
    cmd += " using 1:" + std::to_string(first + static_cast<int>(i)) + " with lines lw 2" +
           (i == 1 ? " dt 2" : "") + " title \"" + titles[i] + "\"";
  }
  return cmd + "\n";
}

}  // namespace demos
