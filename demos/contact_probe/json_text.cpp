// A DOM-building SAX handler that remembers where parsing failed.
#include "json_text.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>

#include <bullet_ext/math.h>

#include <vector>

namespace contact_probe {
namespace {

using json = nlohmann::json;

class PositionedBuilder final : public nlohmann::json_sax<json> {
 public:
  bool null() override { return add(json(nullptr)); }
  bool boolean(bool v) override { return add(json(v)); }
  bool number_integer(number_integer_t v) override { return add(json(v)); }
  bool number_unsigned(number_unsigned_t v) override { return add(json(v)); }
  bool number_float(number_float_t v, const string_t& /*text*/) override { return add(json(v)); }
  bool string(string_t& v) override { return add(json(std::move(v))); }
  bool binary(binary_t& v) override { return add(json::binary(std::move(v))); }
  bool start_object(std::size_t /*elements*/) override { return open(json::object()); }
  bool key(string_t& k) override {
    pendingKey_ = std::move(k);
    return true;
  }
  bool end_object() override { return close(); }
  bool start_array(std::size_t /*elements*/) override { return open(json::array()); }
  bool end_array() override { return close(); }
  bool parse_error(std::size_t position, const std::string& /*last_token*/,
                   const nlohmann::json::exception& ex) override {
    failed_ = true;
    position_ = position;
    message_ = ex.what();
    return false;
  }

  bool failed() const { return failed_; }
  std::size_t position() const { return position_; }
  const std::string& message() const { return message_; }
  json& root() { return root_; }

 private:
  // Adds a value to the innermost open container (or makes it the root) and returns it.
  // The containers on the stack are never modified while a child of theirs is open, so the
  // pointers stay valid.
  json* insert(json&& v) {
    if (stack_.empty()) {
      root_ = std::move(v);
      return &root_;
    }
    json& top = *stack_.back();
    if (top.is_array()) {
      top.push_back(std::move(v));
      return &top.back();
    }
    json& slot = top[pendingKey_];  // a repeated key keeps the last value, as nlohmann does
    slot = std::move(v);
    return &slot;
  }
  bool add(json&& v) {
    insert(std::move(v));
    return true;
  }
  bool open(json&& container) {
    stack_.push_back(insert(std::move(container)));
    return true;
  }
  bool close() {
    stack_.pop_back();
    return true;
  }

  json root_;
  std::vector<json*> stack_;
  std::string pendingKey_;
  bool failed_ = false;
  std::size_t position_ = 0;
  std::string message_;
};

// "[json.exception.parse_error.101] parse error at line 1, column 2: syntax error ..." ->
// "syntax error ...": the position is reported separately.
std::string plainMessage(std::string m) {
  if (!m.empty() && m[0] == '[') {
    const std::size_t end = m.find("] ");
    if (end != std::string::npos) m = m.substr(end + 2);
  }
  if (m.rfind("parse error", 0) == 0) {
    const std::size_t colon = m.find(": ");
    if (colon != std::string::npos) m = m.substr(colon + 2);
  }
  return m;
}

}  // namespace

TextPosition positionOf(const std::string& text, std::size_t offset) {
  if (offset > text.size()) offset = text.size();
  TextPosition p;
  std::size_t lineStart = 0;
  for (std::size_t i = 0; i < offset; ++i) {
    if (text[i] == '\n') {
      ++p.line;
      lineStart = i + 1;
    }
  }
  p.column = offset - lineStart + 1;
  return p;
}

JsonParseResult parseJson(const std::string& text) {
  JsonParseResult r;
  PositionedBuilder builder;
  bool parsed = false;
  try {
    parsed = json::sax_parse(text, &builder, json::input_format_t::json, /*strict=*/true);
  } catch (const std::exception& e) {  // not expected: the handler returns false instead
    r.message = plainMessage(e.what());
    return r;
  }
  if (!parsed || builder.failed()) {
    // nlohmann's position counts the characters read, the offending one included.
    const std::size_t read = builder.position();
    r.where = positionOf(text, read > 0 ? read - 1 : 0);
    r.message = builder.failed() ? plainMessage(builder.message()) : "invalid JSON";
    return r;
  }
  r.ok = true;
  r.value = std::move(builder.root());
  return r;
}

namespace {
bool readAll(std::FILE* f, std::string& text) {
  char buffer[1 << 16];
  std::size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0) text.append(buffer, n);
  return std::ferror(f) == 0;
}
}  // namespace

std::string join(const std::string& path, const char* key) {
  return path.empty() ? std::string(key) : path + "." + key;
}

std::string fmt(double x) {
  std::ostringstream s;
  s.precision(17);
  s << x;
  return s.str();
}

void fail(const std::string& path, const std::string& what) { throw bullet_ext::InvalidInput(path + ": " + what); }

const nlohmann::json* findKey(const nlohmann::json& object, const char* key) {
  const auto it = object.find(key);
  return it == object.end() ? nullptr : &*it;
}

const nlohmann::json& requireKey(const nlohmann::json& object, const char* key, const std::string& path,
                                 const std::string& why) {
  const nlohmann::json* v = findKey(object, key);
  if (v == nullptr) fail(join(path, key), "missing (" + why + ")");
  return *v;
}

void warnUnknownKeys(const nlohmann::json& object, std::initializer_list<const char*> known,
                     const std::string& path, const std::string& context, std::vector<std::string>& warnings) {
  for (auto it = object.begin(); it != object.end(); ++it) {
    bool isKnown = false;
    for (const char* k : known) isKnown = isKnown || it.key() == k;
    if (isKnown) continue;
    std::string list;
    for (const char* k : known) list += (list.empty() ? "" : ", ") + std::string(k);
    warnings.push_back(join(path, it.key().c_str()) + ": unknown key, ignored (" + context + " has " + list + ")");
  }
}

bool readInput(const std::string& path, std::string& text, std::string& error) {
  if (path == "-") {
    if (readAll(stdin, text)) return true;
    error = std::string("cannot read standard input: ") + std::strerror(errno);
    return false;
  }
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    error = "cannot read " + path + ": is a directory";
    return false;
  }
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    error = "cannot read " + path + ": " + std::strerror(errno);
    return false;
  }
  const bool ok = readAll(f, text);
  const int readErrno = errno;
  std::fclose(f);
  if (!ok) error = "cannot read " + path + ": " + std::strerror(readErrno);
  return ok;
}

}  // namespace contact_probe
