// demo_stability: every stability case (stability_cases.h) with every contact method, the
// outcome of each run classified (stable, energy gain, NaN, tunnelling, explosion), as a CSV,
// a markdown table (cases as rows, methods as columns) and an optional heat map.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "demo_scene.h"
#include "gnuplot.h"
#include "stability_cases.h"

namespace {

using namespace demos::stability;
using demos::json;

constexpr const char* kDescription =
    "demo_stability: scenes where contact methods are known to fail, each run with every contact\n"
    "method (volume, penetration, penetration_mpr, bullet), and the outcome of each run.\n"
    "\n"
    "Cases: a GJK face overlap of 0.1 between unit cubes; a cube in a cube's corner; a box on a\n"
    "static 128 x 1 x 128 box with zero margin; a 0.056 mm face overlap; a cube 90 % deep in a\n"
    "slab; a thin plate at 20 m/s onto a thin shelf; dt 1.1 x the critical step; a box sliding\n"
    "across a gap; a 1:1000 mass-ratio stack; a box wholly inside another. All elastic.\n"
    "\n"
    "Outcomes (the first that applies): nan (a non-finite state), explosion (a point faster\n"
    "than 10 x the speed the case's energy allows, or a body removed by Bullet), tunnelling (a\n"
    "watched body ends on the wrong side of its support), energy_gain (max (E - E0) / E_scale\n"
    "above 1 %), stable. E_scale is the case's energy scale (stability_cases.h).\n"
    "\n"
    "Writes DIR/demo_stability.csv (one row per case and method: outcome, energy change, max\n"
    "speed against the budget, the runner's warnings), DIR/demo_stability_grid.csv and\n"
    "DIR/demo_stability.png (a heat map: cases as rows, methods as columns, each cell coloured\n"
    "by its outcome and labelled with its relative energy change; green is stable). stdout: the\n"
    "table in markdown (ready for the README), then one JSON line with the outcomes.";

std::string sci(double x, int digits = 2) {
  if (!std::isfinite(x)) return "n/a";
  std::ostringstream s;
  s.precision(digits);
  s << std::scientific << x;
  return s.str();
}

// One CSV field: quoted, inner quotes doubled.
std::string quoted(const std::string& text) {
  std::string q = "\"";
  for (char ch : text) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return q + "\"";
}

std::string joined(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& s : items) out += (out.empty() ? "" : " | ") + s;
  return out;
}

int outcomeCode(Outcome o) {
  switch (o) {
    case Outcome::Stable:
      return 0;
    case Outcome::EnergyGain:
      return 1;
    case Outcome::Tunnelling:
      return 2;
    case Outcome::Explosion:
      return 3;
    case Outcome::NaN:
      return 4;
  }
  return 4;
}

// The table cell: outcome, relative energy change, warning markers.
std::string cell(const CaseRun& r) {
  std::string s = outcomeName(r.classification.outcome);
  s += " (" + sci(r.classification.energyGain, 1) + ")";
  if (r.criticalStepWarning) s += " [dt]";
  if (r.containedWarning) s += " [inside]";
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{kDescription};
  std::string outDir = ".";
  bool noPng = false, quick = false;
  app.add_option("--out-dir", outDir, "directory for the CSV and PNG files")->capture_default_str();
  app.add_flag("--no-png", noPng, "skip the chart (gnuplot)");
  app.add_flag("--quick", quick,
               "every run a quarter of its steps (a smoke test; outcomes differ)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);  // prints the help, or the error
    return rc == 0 ? 0 : 2;
  }

  try {
    const auto start = std::chrono::steady_clock::now();
    const std::vector<StabilityCase> cases = stabilityCases(quick);
    const std::vector<std::string>& methods = stabilityMethods();
    std::vector<std::vector<CaseRun>> runs;
    for (const StabilityCase& c : cases) {
      runs.emplace_back();
      for (const std::string& m : methods) runs.back().push_back(runCase(c, m));
    }

    // The CSV: one row per run.
    const std::string csvPath = demos::outputPath(outDir, "demo_stability.csv");
    {
      demos::CsvFile csv(
          csvPath,
          "case,method,outcome,energy_gain,energy_initial,energy_max,energy_final,"
          "energy_scale,max_point_speed,speed_budget,speed_ratio,worst_clearance,status,"
          "steps,dt,critical_dt,critical_step_warning,contained_warning,wall_seconds,"
          "warnings");
      for (std::size_t i = 0; i < cases.size(); ++i) {
        for (const CaseRun& r : runs[i]) {
          const Classification& k = r.classification;
          csv.row(r.caseId, r.method, outcomeName(k.outcome), k.energyGain, r.energyInitial,
                  r.energyMax, r.energyFinal, cases[i].limits.energyScale,
                  r.observation.maxPointSpeed, k.speedBudget, k.speedRatio, k.worstClearance,
                  r.status, r.steps, r.dt, r.criticalDt, r.criticalStepWarning ? 1 : 0,
                  r.containedWarning ? 1 : 0, r.wallSeconds, quoted(joined(r.warnings)));
        }
      }
    }
    // The grid for the heat map: row index (case), column index (method), code, label.
    const std::string gridPath = demos::outputPath(outDir, "demo_stability_grid.csv");
    {
      demos::CsvFile grid(gridPath,
                          "case_index,method_index,outcome_code,case,method,outcome,gain_label");
      for (std::size_t i = 0; i < cases.size(); ++i) {
        for (std::size_t j = 0; j < methods.size(); ++j) {
          const CaseRun& r = runs[i][j];
          std::string gain = "dE/Es " + sci(r.classification.energyGain, 1);
          if (r.criticalStepWarning) gain += " [dt]";
          if (r.containedWarning) gain += " [inside]";
          grid.row(i, j, outcomeCode(r.classification.outcome), cases[i].id, methods[j],
                   outcomeName(r.classification.outcome), quoted(gain));
        }
      }
    }

    // The markdown table.
    std::cout << "Outcome per case and method (relative energy change max (E - E0) / E_scale in "
                 "brackets; [dt]: the runner's critical-step warning, [inside]: its wholly-inside "
                 "warning)"
              << (quick ? " -- QUICK RUN: a quarter of the steps, not the documented outcomes" : "")
              << "\n\n| case |";
    for (const std::string& m : methods) std::cout << " " << m << " |";
    std::cout << "\n| --- |";
    for (std::size_t j = 0; j < methods.size(); ++j) std::cout << " --- |";
    std::cout << "\n";
    for (std::size_t i = 0; i < cases.size(); ++i) {
      std::cout << "| " << cases[i].id << " |";
      for (const CaseRun& r : runs[i]) std::cout << " " << cell(r) << " |";
      std::cout << "\n";
    }
    std::cout << "\nCases:\n";
    for (const StabilityCase& c : cases) std::cout << "- " << c.id << ": " << c.title << "\n";

    // The heat map, from the grid file.
    bool png = false;
    const std::string pngPath = demos::outputPath(outDir, "demo_stability.png");
    if (!noPng) {
      std::ostringstream gp;
      gp << "set terminal pngcairo size 1100,700 noenhanced font ',11'\n"
         << "set output '" << pngPath << "'\n"
         << "set datafile separator ','\n"
         << "set title 'Stability cases: outcome per contact method (dE/Es = max (E - E0) / "
            "E_scale; "
            "[dt], [inside]: runner warnings)'\n"
         << "set xlabel 'contact method'\nset ylabel 'case'\n"
         << "set xrange [-0.5:" << static_cast<double>(methods.size()) - 0.5 << "]\n"
         << "set yrange [" << static_cast<double>(cases.size()) - 0.5 << ":-0.5]\n"
         << "set cbrange [-0.5:4.5]\n"
         << "set palette maxcolors 5\n"
         << "set palette defined (0 '#66bb6a', 1 '#66bb6a', 1 '#ffca28', 2 '#ffca28', 2 '#ff8a65', "
            "3 '#ff8a65', "
            "3 '#e53935', 4 '#e53935', 4 '#ab47bc', 5 '#ab47bc')\n"
         << "set cbtics ('stable' 0, 'energy gain' 1, 'tunnelling' 2, 'explosion' 3, 'NaN' 4)\n"
         << "set cblabel 'outcome'\nset rmargin 16\n"
         << "set xtics (";
      for (std::size_t j = 0; j < methods.size(); ++j)
        gp << (j ? ", " : "") << "'" << methods[j] << "' " << j;
      gp << ")\nset ytics (";
      for (std::size_t i = 0; i < cases.size(); ++i)
        gp << (i ? ", " : "") << "'" << cases[i].id << "' " << i;
      gp << ")\nset lmargin 22\nunset key\n"
         << "plot '" << gridPath << "' skip 1 using 2:1:3 with image, \\\n"
         << "     '' skip 1 using 2:($1 - 0.13):6 with labels font ',11', \\\n"
         << "     '' skip 1 using 2:($1 + 0.17):7 with labels font ',9'\n";
      png = demos::runGnuplot(gp.str());
    }

    // The final JSON line: outcomes per method, and per case.
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    json counts = json::object(), table = json::object();
    for (const std::string& m : methods) {
      counts[m] = json::object();
      for (Outcome o : allOutcomes()) counts[m][outcomeName(o)] = 0;
    }
    int volumeAsExpected = 0;
    for (std::size_t i = 0; i < cases.size(); ++i) {
      table[cases[i].id] = json::object();
      for (const CaseRun& r : runs[i]) {
        const char* o = outcomeName(r.classification.outcome);
        counts[r.method][o] = counts[r.method][o].get<int>() + 1;
        table[cases[i].id][r.method] = o;
        if (r.method == "volume" && r.classification.outcome == cases[i].volumeExpected)
          ++volumeAsExpected;
      }
    }
    json summary;
    summary["demo"] = "demo_stability";
    summary["quick"] = quick;
    summary["cases"] = cases.size();
    summary["methods"] = methods;
    summary["volume_as_expected"] = volumeAsExpected;
    summary["outcome_counts"] = counts;
    summary["outcomes"] = table;
    summary["csv"] = csvPath;
    summary["png"] = png ? json(pngPath) : json(nullptr);
    summary["wall_seconds"] = wall;
    std::cout << "\n" << summary.dump() << "\n";
  } catch (const std::exception& e) {
    std::cerr << "demo_stability: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
