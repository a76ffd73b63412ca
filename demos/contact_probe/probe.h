// The probe's work, apart from the command line: case file in, JSON Lines out.
#pragma once

#include <iosfwd>
#include <nlohmann/json.hpp>
#include <string>

namespace contact_probe {

// Exit statuses (a promise to users' scripts).
inline constexpr int kExitOk = 0;         // every case answered
inline constexpr int kExitCaseError = 1;  // at least one case has an "error"
inline constexpr int kExitFileError = 2;  // unreadable file, invalid JSON, malformed top level,
                                          // bad potential, bad command line

// Runs a parsed case document: writes one JSON line per case to `out`, in input order, and
// whole-file errors and warnings to `err` (prefixed with `source`). Returns the exit status.
// Never throws; never prints a non-finite number.
int runDocument(const nlohmann::json& doc, const std::string& source, std::ostream& out,
                std::ostream& err);

// Parses `text` (the contents of `source`) and runs it. Invalid JSON is reported on `err`
// with its line and column. Returns the exit status.
int runText(const std::string& text, const std::string& source, std::ostream& out,
            std::ostream& err);

}  // namespace contact_probe
