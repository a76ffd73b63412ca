// Files for the suites that run the tools: a scratch directory removed at exit, reading and
// writing whole files, and shell quoting.
#pragma once

#include <filesystem>
#include <string>

namespace bullet_ext::testing {

// This process's scratch directory (created on first use, removed at exit).
const std::filesystem::path& scratchDir();
// A fresh path in it, named after `stem`.
std::filesystem::path scratchFile(const std::string& stem);
std::string readFile(const std::filesystem::path& p);
void writeFile(const std::filesystem::path& p, const std::string& text);
// `s` in single quotes for /bin/sh.
std::string quoted(const std::string& s);

}  // namespace bullet_ext::testing
