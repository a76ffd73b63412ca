// Charts for the headless demos: a gnuplot script piped to gnuplot (Debian gnuplot-nox).
#pragma once

#include <cstdio>
#include <iostream>
#include <string>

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

}  // namespace demos
