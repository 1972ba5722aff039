#include "core/config_schema.h"

namespace bipedlab {

std::string config_keys_markdown(const std::vector<ConfigKeyDoc>& keys) {
  // a cell's '|' would end it early
  auto cell = [](std::string s) {
    for (std::size_t i = s.find('|'); i != std::string::npos; i = s.find('|', i + 2))
      s.replace(i, 1, "\\|");
    return s;
  };
  std::string md = "| key | type | range | default | meaning |\n|---|---|---|---|---|\n";
  for (const ConfigKeyDoc& k : keys)
    md += "| `" + k.key + "` | " + cell(k.type) + " | " + cell(k.range) + " | " +
          (k.fallback.empty() ? "" : "`" + cell(k.fallback) + "`") + " | " + cell(k.doc) + " |\n";
  return md;
}

}  // namespace bipedlab
