#include "core/io/yaml.h"

#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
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

// EuRoC and OpenCV write "%YAML:1.0" as their first line; YAML's directive is "%YAML 1.0", and
// yaml-cpp rejects the colon form. It is blanked (the line numbers stay those of the file).
std::string withoutOpenCvDirective(std::string_view text) {
  std::string body(text);
  std::size_t start = 0;
  while (start < body.size() && (body[start] == ' ' || body[start] == '\t')) ++start;
  if (body.compare(start, 6, "%YAML:") == 0) {
    const std::size_t end = body.find('\n', start);
    body.replace(start, (end == std::string::npos ? body.size() : end) - start, "");
  }
  return body;
}

Status parseError(const std::string& source, int line, const std::string& message) {
  return Status(StatusCode::kParseError, source + ":" + std::to_string(line) + ": " + message);
}

// Where each of the first documents of a stream starts: the mark of its first node.
class FirstNodeMark : public YAML::EventHandler {
 public:
  const YAML::Mark& mark() const { return mark_; }

  void OnDocumentStart(const YAML::Mark&) override {}
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& mark, YAML::anchor_t) override { note(mark); }
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t) override { note(mark); }
  void OnScalar(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                const std::string&) override {
    note(mark);
  }
  void OnSequenceStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {
    note(mark);
  }
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                  YAML::EmitterStyle::value) override {
    note(mark);
  }
  void OnMapEnd() override {}

 private:
  void note(const YAML::Mark& mark) {
    if (!seen_) mark_ = mark;
    seen_ = true;
  }
  YAML::Mark mark_ = YAML::Mark::null_mark();
  bool seen_ = false;
};

// The stream holds one document (or none). yaml-cpp 0.7 cannot be asked that through
// YAML::LoadAll: on a token that cannot start a node where a document's node is expected
// (",x", "---\n,x", "[a]\n,x") its parser reports an empty document without consuming the
// token, so LoadAll collects empty documents until memory runs out (yaml-cpp issue #1040,
// fixed upstream by PR #1319 after 0.7; found here by fuzz_yaml). The documents are walked
// here one at a time, at most three: a document that starts where the one before it started
// is that stuck token.
Status checkSingleDocument(const std::string& text, const std::string& source) {
  std::istringstream in(text);
  YAML::Parser parser(in);
  YAML::Mark first[3];
  int documents = 0;
  while (documents < 3) {
    FirstNodeMark handler;
    if (!parser.HandleNextDocument(handler)) break;
    first[documents] = handler.mark();
    if (documents > 0 && first[documents].pos == first[documents - 1].pos) {
      const YAML::Mark& at = first[documents];
      const std::size_t pos = std::min(static_cast<std::size_t>(std::max(at.pos, 0)), text.size());
      return parseError(source, at.line + 1,
                        "column " + std::to_string(at.column + 1) + ": unexpected " +
                            boundedQuote(std::string_view(text).substr(pos, 1)) +
                            " where a node is expected");
    }
    ++documents;
  }
  if (documents > 1) {
    return parseError(source, first[1].line + 1, "multiple documents are not supported");
  }
  return Status::ok();
}

}  // namespace

// yaml-cpp's node tree copied into YamlNodes, which keep the line and key path every error
// names. The copy is bounded: nesting (yaml-cpp's own parser stops at 2000 levels; a
// calibration or parameter file nests 3 or 4) and the node count, since aliases share nodes
// in yaml-cpp and a few lines of them ("billion laughs") expand exponentially when copied.
class YamlBuilder {
 public:
  static constexpr int kMaxDepth = 64;
  static constexpr long kMaxNodes = 1L << 16;  // calibration and config files have < 1000

  explicit YamlBuilder(const std::string& source) : source_(source) {}

  static int lineOf(const YAML::Node& node) {
    return node.Mark().line >= 0 ? node.Mark().line + 1 : 1;
  }

  static void emptyMap(YamlNode* out) {
    out->kind_ = YamlNode::Kind::kMap;
    out->line_ = 1;
  }

  // `line`: where the node is named (a map value's key), else where it starts.
  Status build(const YAML::Node& in, int line, int depth, std::string path, YamlNode* out) {
    if (depth > kMaxDepth) {
      return parseError(source_, line,
                        "nesting deeper than " + std::to_string(kMaxDepth) + " levels");
    }
    if (++nodes_ > kMaxNodes) {
      return parseError(source_, line,
                        "more than " + std::to_string(kMaxNodes) + " nodes (aliases expanded)");
    }
    out->line_ = line;
    out->path_ = std::move(path);
    switch (in.Type()) {
      case YAML::NodeType::Scalar:
        out->kind_ = YamlNode::Kind::kScalar;
        out->scalar_ = in.Scalar();
        return Status::ok();
      case YAML::NodeType::Sequence: {
        out->kind_ = YamlNode::Kind::kSequence;
        out->items_.resize(in.size());
        std::size_t i = 0;
        for (const YAML::Node& item : in) {
          CANOPY_RETURN_IF_ERROR(build(item, lineOf(item), depth + 1,
                                       out->path_ + "[" + std::to_string(i) + "]",
                                       &out->items_[i]));
          ++i;
        }
        return Status::ok();
      }
      case YAML::NodeType::Map: {
        out->kind_ = YamlNode::Kind::kMap;
        out->entries_.reserve(in.size());
        for (const auto& entry : in) {
          const int key_line = lineOf(entry.first);
          if (!entry.first.IsScalar())
            return parseError(source_, key_line, "a key that is not a scalar");
          const std::string& key = entry.first.Scalar();
          if (key.empty()) return parseError(source_, key_line, "empty key");
          if (out->find(key) != nullptr) {
            return parseError(source_, key_line, "duplicate key " + boundedQuote(key));
          }
          out->entries_.emplace_back(key, YamlNode());
          CANOPY_RETURN_IF_ERROR(build(entry.second, key_line, depth + 1,
                                       out->path_.empty() ? key : out->path_ + "/" + key,
                                       &out->entries_.back().second));
        }
        return Status::ok();
      }
      case YAML::NodeType::Null:
      case YAML::NodeType::Undefined:
        out->kind_ = YamlNode::Kind::kNull;
        return Status::ok();
    }
    return Status::ok();
  }

 private:
  const std::string& source_;
  long nodes_ = 0;
};

Expected<YamlDocument> YamlDocument::parse(std::string_view text, std::string source_name) {
  YamlDocument doc;
  doc.source_ = std::move(source_name);
  const std::string body = withoutOpenCvDirective(text);
  YAML::Node root;
  try {
    CANOPY_RETURN_IF_ERROR(checkSingleDocument(body, doc.source_));
    root = YAML::Load(body);
  } catch (const YAML::DeepRecursion& e) {  // yaml-cpp's own bound, 2000 levels
    return parseError(doc.source_, e.mark.line >= 0 ? e.mark.line + 1 : 1,
                      "nesting deeper than " + std::to_string(YamlBuilder::kMaxDepth) + " levels");
  } catch (const YAML::Exception& e) {
    // e.msg is yaml-cpp's message without its own position prefix.
    return parseError(doc.source_, e.mark.line >= 0 ? e.mark.line + 1 : 1, e.msg);
  } catch (const std::exception& e) {  // std::bad_alloc and the like: refused, never thrown on
    return Status(StatusCode::kParseError, doc.source_ + ": " + e.what());
  }
  YamlBuilder builder(doc.source_);
  if (!root.IsDefined() || root.IsNull()) {
    builder.emptyMap(&doc.root_);  // an empty file is an empty map
    return doc;
  }
  if (!root.IsMap()) {
    return parseError(doc.source_, root.Mark().line + 1,
                      root.IsScalar() ? "expected 'key: value', got " + boundedQuote(root.Scalar())
                                      : std::string("the document is not a map"));
  }
  try {
    CANOPY_RETURN_IF_ERROR(builder.build(root, YamlBuilder::lineOf(root), 0, "", &doc.root_));
  } catch (const std::exception& e) {
    return Status(StatusCode::kParseError, doc.source_ + ": " + e.what());
  }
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
