#include "core/io/yaml.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/common/parse_number.h"
#include "core/common/quote.h"

namespace canopy::io {

const YamlNode* YamlNode::find(std::string_view key) const {
  for (const auto& [name, child] : entries_) {
    if (name == key) return &child;
  }
  return nullptr;
}

namespace {

struct Line {
  int number = 0;    // 1-based in the file
  int indent = 0;    // leading spaces
  std::string text;  // without indentation, comment and trailing blanks
};

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

// Position of a '#' that starts a comment (at the start or after a blank, outside quotes).
std::size_t commentStart(std::string_view s) {
  char quote = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (quote != 0) {
      if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '#' && (i == 0 || s[i - 1] == ' ' || s[i - 1] == '\t')) {
      return i;
    }
  }
  return std::string_view::npos;
}

// Reads text a character at a time and knows whether it stands inside quotes and how deep
// inside flow brackets ([...] and {...}): what finding a key's ':' and joining the lines
// of a flow collection both need.
struct FlowScanner {
  char quote = 0;
  int depth = 0;
  // Takes `c`; true when it is plain text (outside quotes, and not a quote or a bracket).
  bool take(char c) {
    if (quote != 0) {
      if (c == quote) quote = 0;
      return false;
    }
    if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '[' || c == '{') {
      ++depth;
    } else if (c == ']' || c == '}') {
      --depth;
    } else {
      return true;
    }
    return false;
  }
};

// Position of the ':' that ends a mapping key (followed by a blank or the end of the
// text, outside quotes and brackets), or npos.
std::size_t keyColon(std::string_view s) {
  FlowScanner scan;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (scan.take(s[i]) && s[i] == ':' && scan.depth == 0 &&
        (i + 1 == s.size() || s[i + 1] == ' ')) {
      return i;
    }
  }
  return std::string_view::npos;
}

std::string unquote(std::string_view s) {
  if (s.size() >= 2 && (s.front() == '"' || s.front() == '\'') && s.back() == s.front()) {
    return std::string(s.substr(1, s.size() - 2));
  }
  return std::string(s);
}

// Drops a leading tag such as "!!opencv-matrix" (tags carry no meaning for this reader).
std::string_view dropTag(std::string_view s) {
  if (s.size() >= 1 && s.front() == '!') {
    const std::size_t blank = s.find(' ');
    return blank == std::string_view::npos ? std::string_view() : trim(s.substr(blank));
  }
  return s;
}

}  // namespace

class YamlParser {
 public:
  // Nesting of blocks and flow collections is bounded: each level is a recursive call, and
  // a hostile file ("[[[[...", or "- - - ..." on one line) must fail with an error instead
  // of overflowing the stack. Calibration and parameter files nest 3 or 4 levels.
  static constexpr int kMaxDepth = 64;

  YamlParser(std::vector<Line> lines, const std::string& source)
      : lines_(std::move(lines)), source_(source) {}

  Status parseDocument(YamlNode* root) {
    root->line_ = lines_.empty() ? 1 : lines_.front().number;
    if (lines_.empty()) {
      root->kind_ = YamlNode::Kind::kMap;  // an empty file is an empty map
      return Status::ok();
    }
    std::size_t i = 0;
    CANOPY_RETURN_IF_ERROR(parseBlock(&i, lines_.front().indent, "", root));
    if (i != lines_.size()) {
      return fail(lines_[i].number, "unexpected indentation");
    }
    return Status::ok();
  }

 private:
  Status fail(int line, const std::string& message) const {
    return Status(StatusCode::kParseError, source_ + ":" + std::to_string(line) + ": " + message);
  }

  static bool isSequenceItem(const std::string& text) {
    return text == "-" || (text.size() >= 2 && text[0] == '-' && text[1] == ' ');
  }

  static std::string childPath(const std::string& parent, const std::string& key) {
    return parent.empty() ? key : parent + "/" + key;
  }

  // Counts one level of nesting for as long as it lives.
  class DepthGuard {
   public:
    explicit DepthGuard(int* depth) : depth_(depth) { ++*depth_; }
    ~DepthGuard() { --*depth_; }
    DepthGuard(const DepthGuard&) = delete;
    DepthGuard& operator=(const DepthGuard&) = delete;
    bool tooDeep() const { return *depth_ > kMaxDepth; }

   private:
    int* depth_;
  };

  Status tooDeep(int line) const {
    return fail(line, "nesting deeper than " + std::to_string(kMaxDepth) + " levels");
  }

  // A block of lines at exactly `indent` starting at *i: a map or a sequence. The caller
  // has set the node's line (where its key is).
  Status parseBlock(std::size_t* i, int indent, const std::string& path, YamlNode* node) {
    const DepthGuard guard(&depth_);
    if (guard.tooDeep()) return tooDeep(lines_[*i].number);
    node->path_ = path;
    if (isSequenceItem(lines_[*i].text)) return parseSequence(i, indent, path, node);
    return parseMap(i, indent, path, node);
  }

  Status parseMap(std::size_t* i, int indent, const std::string& path, YamlNode* node) {
    node->kind_ = YamlNode::Kind::kMap;
    while (*i < lines_.size() && lines_[*i].indent == indent && !isSequenceItem(lines_[*i].text)) {
      const Line& line = lines_[*i];
      const std::size_t colon = keyColon(line.text);
      if (colon == std::string::npos) {
        return fail(line.number, "expected 'key: value', got " + boundedQuote(line.text));
      }
      const std::string key = unquote(trim(std::string_view(line.text).substr(0, colon)));
      if (key.empty()) return fail(line.number, "empty key");
      if (node->find(key) != nullptr)
        return fail(line.number, "duplicate key " + boundedQuote(key));
      const std::string_view rest = trim(std::string_view(line.text).substr(colon + 1));
      YamlNode child;
      CANOPY_RETURN_IF_ERROR(parseValue(i, indent, rest, childPath(path, key), line.number, &child,
                                        /*sequence_may_share_indent=*/true));
      node->entries_.emplace_back(key, std::move(child));
    }
    return Status::ok();
  }

  Status parseSequence(std::size_t* i, int indent, const std::string& path, YamlNode* node) {
    node->kind_ = YamlNode::Kind::kSequence;
    while (*i < lines_.size() && lines_[*i].indent == indent && isSequenceItem(lines_[*i].text)) {
      Line& line = lines_[*i];
      const std::string item_path = path + "[" + std::to_string(node->items_.size()) + "]";
      const std::string_view rest = trim(std::string_view(line.text).substr(1));
      YamlNode child;
      if (!rest.empty() && keyColon(rest) != std::string::npos && rest.front() != '[' &&
          rest.front() != '"' && rest.front() != '\'') {
        // "- key: value": a map whose first entry is on the item's line. Re-read the line as
        // that entry, indented to where the key starts.
        const int key_indent = indent + static_cast<int>(line.text.size() - rest.size());
        line.text = std::string(rest);
        line.indent = key_indent;
        child.line_ = line.number;
        CANOPY_RETURN_IF_ERROR(parseBlock(i, key_indent, item_path, &child));
      } else {
        CANOPY_RETURN_IF_ERROR(parseValue(i, indent, rest, item_path, line.number, &child,
                                          /*sequence_may_share_indent=*/false));
      }
      node->items_.push_back(std::move(child));
    }
    return Status::ok();
  }

  // The value after "key:" or "-" on line *i (text `rest`); advances *i past it.
  Status parseValue(std::size_t* i, int indent, std::string_view rest, const std::string& path,
                    int line_number, YamlNode* node, bool sequence_may_share_indent) {
    node->path_ = path;
    node->line_ = line_number;
    rest = dropTag(rest);
    ++*i;
    if (rest.empty()) {
      if (*i < lines_.size() && lines_[*i].indent > indent) {
        return parseBlock(i, lines_[*i].indent, path, node);
      }
      if (sequence_may_share_indent && *i < lines_.size() && lines_[*i].indent == indent &&
          isSequenceItem(lines_[*i].text)) {
        return parseSequence(i, indent, path, node);
      }
      node->kind_ = YamlNode::Kind::kNull;
      return Status::ok();
    }
    if (rest.front() == '[' || rest.front() == '{') {
      // A flow collection, possibly continued on the following (more indented) lines. The
      // scanner sees each line once (rescanning the joined text per line would be quadratic).
      std::string flow(rest);
      FlowScanner scan;
      for (char c : flow) scan.take(c);
      while (scan.depth > 0) {
        if (*i >= lines_.size())
          return fail(line_number, "unterminated '" + flow.substr(0, 1) + "'");
        flow += ' ';
        flow += lines_[*i].text;
        for (char c : lines_[*i].text) scan.take(c);
        ++*i;
      }
      std::size_t pos = 0;
      CANOPY_RETURN_IF_ERROR(parseFlow(flow, &pos, path, line_number, node));
      skipBlanks(flow, &pos);
      if (pos != flow.size()) return fail(line_number, "trailing text after flow collection");
      return Status::ok();
    }
    if (rest.front() == '|' || rest.front() == '>' || rest.front() == '&' || rest.front() == '*') {
      return fail(line_number, "block scalars, anchors and aliases are not supported");
    }
    if ((rest.front() == '"' || rest.front() == '\'') &&
        (rest.size() < 2 || rest.back() != rest.front())) {
      return fail(line_number, "unterminated quoted scalar");
    }
    node->kind_ = YamlNode::Kind::kScalar;
    node->scalar_ = unquote(rest);
    return Status::ok();
  }

  static void skipBlanks(const std::string& s, std::size_t* pos) {
    while (*pos < s.size() && s[*pos] == ' ') ++*pos;
  }

  // A flow sequence "[a, b, [c]]" or flow map "{k: v, ...}" starting at s[*pos].
  Status parseFlow(const std::string& s, std::size_t* pos, const std::string& path, int line,
                   YamlNode* node) {
    const DepthGuard guard(&depth_);
    if (guard.tooDeep()) return tooDeep(line);
    node->path_ = path;
    node->line_ = line;
    const char open = s[*pos];
    const char close = open == '[' ? ']' : '}';
    node->kind_ = open == '[' ? YamlNode::Kind::kSequence : YamlNode::Kind::kMap;
    ++*pos;
    skipBlanks(s, pos);
    if (*pos < s.size() && s[*pos] == close) {
      ++*pos;
      return Status::ok();
    }
    while (true) {
      std::string key;
      if (open == '{') {
        const std::size_t colon = s.find(':', *pos);
        if (colon == std::string::npos) return fail(line, "expected 'key: value' in '{...}'");
        key = unquote(trim(std::string_view(s).substr(*pos, colon - *pos)));
        *pos = colon + 1;
        skipBlanks(s, pos);
      }
      const std::string item_path = open == '{'
                                        ? childPath(path, key)
                                        : path + "[" + std::to_string(node->items_.size()) + "]";
      YamlNode item;
      if (*pos < s.size() && (s[*pos] == '[' || s[*pos] == '{')) {
        CANOPY_RETURN_IF_ERROR(parseFlow(s, pos, item_path, line, &item));
      } else {
        std::size_t end = *pos;
        char quote = 0;
        while (end < s.size()) {
          const char c = s[end];
          if (quote != 0) {
            if (c == quote) quote = 0;
          } else if (c == '"' || c == '\'') {
            quote = c;
          } else if (c == ',' || c == close) {
            break;
          }
          ++end;
        }
        const std::string_view text = trim(std::string_view(s).substr(*pos, end - *pos));
        if (text.empty()) return fail(line, "empty item in flow collection");
        item.kind_ = YamlNode::Kind::kScalar;
        item.path_ = item_path;
        item.line_ = line;
        item.scalar_ = unquote(text);
        *pos = end;
      }
      if (open == '[') {
        node->items_.push_back(std::move(item));
      } else {
        node->entries_.emplace_back(key, std::move(item));
      }
      skipBlanks(s, pos);
      if (*pos >= s.size()) return fail(line, std::string("missing '") + close + "'");
      if (s[*pos] == close) {
        ++*pos;
        return Status::ok();
      }
      if (s[*pos] != ',') return fail(line, std::string("expected ',' or '") + close + "'");
      ++*pos;
      skipBlanks(s, pos);
    }
  }

  std::vector<Line> lines_;
  const std::string& source_;
  int depth_ = 0;
};

Expected<YamlDocument> YamlDocument::parse(std::string_view text, std::string source_name) {
  std::vector<Line> lines;
  int number = 0;
  bool seen_content = false;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view raw = text.substr(start, end - start);
    start = end + 1;
    ++number;
    if (!raw.empty() && raw.back() == '\r') raw.remove_suffix(1);
    const std::size_t hash = commentStart(raw);
    if (hash != std::string_view::npos) raw = raw.substr(0, hash);
    int indent = 0;
    while (indent < static_cast<int>(raw.size()) && raw[indent] == ' ') ++indent;
    const std::string_view content = trim(raw);
    if (content.empty()) continue;
    if (raw[indent] == '\t') {
      return Status(StatusCode::kParseError,
                    source_name + ":" + std::to_string(number) + ": tab used for indentation");
    }
    if (!seen_content && content.front() == '%') continue;  // "%YAML:1.0", "%YAML 1.2"
    if (content == "---") {
      if (seen_content) {
        return Status(StatusCode::kParseError, source_name + ":" + std::to_string(number) +
                                                   ": multiple documents are not supported");
      }
      continue;
    }
    seen_content = true;
    lines.push_back(Line{number, indent, std::string(content)});
    if (end == text.size()) break;
  }
  YamlDocument doc;
  doc.source_ = std::move(source_name);
  YamlParser parser(std::move(lines), doc.source_);
  CANOPY_RETURN_IF_ERROR(parser.parseDocument(&doc.root_));
  return doc;
}

Expected<YamlDocument> YamlDocument::load(const std::string& path) {
  // A folder opens as a stream that reads nothing, which would parse as an empty document:
  // every setting silently at its default.
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    return Status(StatusCode::kIoError, path + ": is a folder, not a file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status(StatusCode::kIoError, path + ": cannot open file");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return Status(StatusCode::kIoError, path + ": read error");
  return parse(buffer.str(), path);
}

namespace {

// A key path as shown in messages: whole when short, else its end (the keys come from the
// file and can be arbitrarily long).
std::string boundedPath(const std::string& path) {
  constexpr std::size_t kMaxPathChars = 2 * kMaxQuotedChars;
  if (path.size() <= kMaxPathChars) return path;
  return "..." + path.substr(path.size() - kMaxPathChars);
}

}  // namespace

Status YamlDocument::error(const YamlNode& node, std::string_view message, StatusCode code) const {
  std::string text = source_ + ":" + std::to_string(node.line()) + ": ";
  if (!node.path().empty()) text += boundedPath(node.path()) + ": ";
  text += message;
  return Status(code, std::move(text));
}

namespace {

// The child `key` of map `node`, or the error that explains its absence.
Expected<const YamlNode*> child(const YamlDocument& doc, const YamlNode& node,
                                std::string_view key) {
  if (!node.isMap()) return doc.error(node, "is not a map", StatusCode::kParseError);
  const YamlNode* found = node.find(key);
  if (found == nullptr) {
    const std::string where =
        node.path().empty() ? std::string() : " in " + boundedPath(node.path());
    return Status(StatusCode::kNotFound, doc.sourceName() + ":" + std::to_string(node.line()) +
                                             ": missing key '" + std::string(key) + "'" + where);
  }
  return found;
}

// A finite number: "nan", "inf" or an overflowing exponent in a calibration or config file is
// an error, not a value that silently poisons what is computed from it.
Expected<double> scalarNumber(const YamlDocument& doc, const YamlNode& node) {
  if (!node.isScalar()) {
    return doc.error(node, "the value is not a number", StatusCode::kParseError);
  }
  Expected<double> value = parseDouble(node.scalar(), "");
  if (!value.isOk()) return doc.error(node, value.status().message(), StatusCode::kParseError);
  return value;
}

Status numbers(const YamlDocument& doc, const YamlNode& node, std::vector<double>* out) {
  if (!node.isSequence()) return doc.error(node, "is not a sequence", StatusCode::kParseError);
  for (const YamlNode& item : node.items()) {
    if (item.isSequence()) {
      CANOPY_RETURN_IF_ERROR(numbers(doc, item, out));
      continue;
    }
    Expected<double> v = scalarNumber(doc, item);
    if (!v.isOk()) return v.status();
    out->push_back(*v);
  }
  return Status::ok();
}

}  // namespace

Expected<double> YamlDocument::getDouble(const YamlNode& node, std::string_view key) const {
  Expected<const YamlNode*> c = child(*this, node, key);
  if (!c.isOk()) return c.status();
  return scalarNumber(*this, **c);
}

Expected<double> YamlDocument::getDoubleOr(const YamlNode& node, std::string_view key,
                                           double fallback) const {
  if (node.isMap() && node.find(key) == nullptr) return fallback;
  return getDouble(node, key);
}

Expected<long long> YamlDocument::getInt(const YamlNode& node, std::string_view key, long long lo,
                                         long long hi) const {
  Expected<const YamlNode*> c = child(*this, node, key);
  if (!c.isOk()) return c.status();
  const YamlNode& n = **c;
  if (!n.isScalar()) return error(n, "the value is not an integer", StatusCode::kParseError);
  Expected<std::int64_t> v = parseInteger(n.scalar(), "", lo, hi);
  if (!v.isOk()) return error(n, v.status().message(), StatusCode::kParseError);
  return static_cast<long long>(*v);
}

Expected<bool> YamlDocument::getBool(const YamlNode& node, std::string_view key) const {
  Expected<const YamlNode*> c = child(*this, node, key);
  if (!c.isOk()) return c.status();
  const YamlNode& n = **c;
  if (n.isScalar()) {
    const std::string& s = n.scalar();
    if (s == "true" || s == "True" || s == "TRUE" || s == "1") return true;
    if (s == "false" || s == "False" || s == "FALSE" || s == "0") return false;
  }
  return error(
      n, (n.isScalar() ? boundedQuote(n.scalar()) : std::string("the value")) + " is not a boolean",
      StatusCode::kParseError);
}

Expected<std::string> YamlDocument::getString(const YamlNode& node, std::string_view key) const {
  Expected<const YamlNode*> c = child(*this, node, key);
  if (!c.isOk()) return c.status();
  if (!(*c)->isScalar()) return error(**c, "is not a scalar", StatusCode::kParseError);
  return (*c)->scalar();
}

Expected<std::vector<double>> YamlDocument::getDoubles(const YamlNode& node, std::string_view key,
                                                       int expected_size) const {
  Expected<const YamlNode*> c = child(*this, node, key);
  if (!c.isOk()) return c.status();
  std::vector<double> out;
  CANOPY_RETURN_IF_ERROR(numbers(*this, **c, &out));
  if (expected_size >= 0 && static_cast<int>(out.size()) != expected_size) {
    return error(
        **c,
        "has " + std::to_string(out.size()) + " numbers, expected " + std::to_string(expected_size),
        StatusCode::kParseError);
  }
  return out;
}

Expected<Eigen::MatrixXd> YamlDocument::getMatrix(const YamlNode& node, std::string_view key,
                                                  int rows, int cols) const {
  Expected<const YamlNode*> c = child(*this, node, key);
  if (!c.isOk()) return c.status();
  const YamlNode& n = **c;
  std::vector<double> data;
  if (n.isMap()) {
    Expected<long long> r = getInt(n, "rows");
    if (!r.isOk()) return r.status();
    Expected<long long> k = getInt(n, "cols");
    if (!k.isOk()) return k.status();
    if (*r != rows || *k != cols) {
      return error(n,
                   "is " + std::to_string(*r) + "x" + std::to_string(*k) + ", expected " +
                       std::to_string(rows) + "x" + std::to_string(cols),
                   StatusCode::kParseError);
    }
    Expected<std::vector<double>> d = getDoubles(n, "data", rows * cols);
    if (!d.isOk()) return d.status();
    data = *d;
  } else if (n.isSequence()) {
    for (const YamlNode& row : n.items()) {
      if (!row.isSequence() || static_cast<int>(row.items().size()) != cols) {
        return error(row, "is not a row of " + std::to_string(cols) + " numbers",
                     StatusCode::kParseError);
      }
    }
    if (static_cast<int>(n.items().size()) != rows) {
      return error(
          n, "has " + std::to_string(n.items().size()) + " rows, expected " + std::to_string(rows),
          StatusCode::kParseError);
    }
    CANOPY_RETURN_IF_ERROR(numbers(*this, n, &data));
  } else {
    return error(n, "is not a matrix", StatusCode::kParseError);
  }
  Eigen::MatrixXd m(rows, cols);
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) m(i, j) = data[static_cast<std::size_t>(i * cols + j)];
  }
  return m;
}

}  // namespace canopy::io
