// The yaml reader from memory, then every typed lookup on every key of every map in the
// document (what the sensor.yaml and config readers do with what they find).
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "core/io/yaml.h"

namespace {

using canopy::io::YamlDocument;
using canopy::io::YamlNode;

// The results are not looked at: a lookup must answer, whatever it answers.
void lookUpAll(const YamlDocument& doc, const YamlNode& node) {
  for (const auto& [key, child] : node.entries()) {
    static_cast<void>(doc.getDouble(node, key));
    static_cast<void>(doc.getInt(node, key));
    static_cast<void>(doc.getBool(node, key));
    static_cast<void>(doc.getString(node, key));
    static_cast<void>(doc.getDoubles(node, key));
    static_cast<void>(doc.getDoubles(node, key, 4));
    static_cast<void>(doc.getMatrix(node, key, 4, 4));
    static_cast<void>(doc.getMatrix(node, key, 1, 2));
    static_cast<void>(doc.getDoubleOr(node, key, 0.0));
    lookUpAll(doc, child);
  }
  for (const YamlNode& item : node.items()) lookUpAll(doc, item);
  static_cast<void>(doc.getDouble(node, "missing"));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  canopy::Expected<YamlDocument> doc = YamlDocument::parse(text, "input.yaml");
  if (doc.isOk()) lookUpAll(*doc, doc->root());
  return 0;
}
