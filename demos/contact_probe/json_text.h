// Reading a JSON document so that the first error is reported by line and column.
//
// nlohmann's parse_error carries a byte offset only, and its number-overflow error
// (out_of_range 406, e.g. for 1e400) carries none; parsing through a SAX handler gets the
// offset of every kind of error, and positionOf() turns it into a line and a column.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <initializer_list>
#include <string>
#include <vector>

namespace contact_probe {

// 1-based line and 1-based column (counted in bytes) of a character of a text.
struct TextPosition {
  std::size_t line = 1;
  std::size_t column = 1;
};

// The position of the byte at 0-based `offset` of `text`; an offset past the end gives the
// position just after the last byte.
TextPosition positionOf(const std::string& text, std::size_t offset);

struct JsonParseResult {
  bool ok = false;
  nlohmann::json value;  // the document when ok
  TextPosition where;    // the offending character when not ok
  std::string message;   // what is wrong, without nlohmann's "[json.exception...]" prefix
};

// Parses one JSON document (trailing non-whitespace is an error). Never throws.
JsonParseResult parseJson(const std::string& text);

// Field access for the validating readers of both tools: every message starts with the
// field's path ("cases[3].a.orientation: ...").
std::string join(const std::string& path, const char* key);  // "a.b", or "b" at the top
std::string fmt(double x);                                    // 17 significant digits
[[noreturn]] void fail(const std::string& path, const std::string& what);  // InvalidInput
const nlohmann::json* findKey(const nlohmann::json& object, const char* key);
const nlohmann::json& requireKey(const nlohmann::json& object, const char* key, const std::string& path,
                                 const std::string& why);
// One warning per key of `object` that is not in `known` ("<path>.<key>: unknown key, ignored
// (<context> has <known>)").
void warnUnknownKeys(const nlohmann::json& object, std::initializer_list<const char*> known,
                     const std::string& path, const std::string& context, std::vector<std::string>& warnings);

// Reads a whole input: the file at `path`, or standard input for "-". On failure returns
// false and sets `error` to "cannot read <what>: <reason>".
bool readInput(const std::string& path, std::string& text, std::string& error);

}  // namespace contact_probe
