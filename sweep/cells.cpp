// The sweep's cells, its evaluation targets, the hashes that name trained models, and the ledger.
#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "data/scenario_io.h"
#include "sweep/sweep.h"
#include "util/error.h"
#include "util/files.h"

namespace tddm::sweep {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

bool is_sampler_key(const std::string& assignment) { return assignment.rfind("inference.", 0) == 0; }

// Splits on commas outside brackets and quotes, so JSON lists stay whole: "[0,1],[2]" -> two values.
std::vector<std::string> split_values(const std::string& text) {
  std::vector<std::string> out(1);
  int depth = 0;
  bool quoted = false;
  for (char c : text) {
    if (c == '"') quoted = !quoted;
    if (!quoted && (c == '[' || c == '{')) ++depth;
    if (!quoted && (c == ']' || c == '}')) --depth;
    if (c == ',' && depth == 0 && !quoted) {
      out.emplace_back();
      continue;
    }
    out.back() += c;
  }
  return out;
}

}  // namespace

Grid parse_grid(const std::string& text) {
  const size_t eq = text.find('=');
  TDDM_CHECK(eq != std::string::npos && eq > 0, "sweep: --grid '", text, "' must be KEY=V1,V2,...");
  Grid g;
  g.key = text.substr(0, eq);
  g.values = split_values(text.substr(eq + 1));
  for (const auto& v : g.values) TDDM_CHECK(!v.empty(), "sweep: --grid '", text, "' has an empty value");
  return g;
}

std::vector<std::string> Cell::training_overrides() const {
  std::vector<std::string> out;
  for (const auto& o : overrides)
    if (!is_sampler_key(o)) out.push_back(o);
  return out;
}

std::vector<std::string> Cell::sampler_overrides() const {
  std::vector<std::string> out;
  for (const auto& o : overrides)
    if (is_sampler_key(o)) out.push_back(o);
  return out;
}

std::vector<Cell> make_cells(const std::string& base_config, const std::vector<std::string>& presets,
                             const std::vector<Grid>& grids) {
  std::vector<std::string> files = presets;
  if (files.empty()) files = {base_config};
  TDDM_CHECK(!files[0].empty(), "sweep: give --config BASE.json or --preset FILES");
  std::vector<Cell> cells;
  for (const auto& f : files) {
    // Odometer over the grids: index[i] picks grids[i]'s value, the last one turning fastest.
    std::vector<size_t> index(grids.size(), 0);
    while (true) {
      Cell c;
      c.config = f;
      std::string name = presets.empty() ? "" : fs::path(f).stem().string();
      for (size_t i = 0; i < grids.size(); ++i) {
        c.overrides.push_back(grids[i].key + "=" + grids[i].values[index[i]]);
        name += (name.empty() ? "" : ",") + c.overrides.back();
      }
      c.name = name.empty() ? "base" : name;
      cells.push_back(c);
      size_t i = grids.size();
      while (i > 0 && ++index[i - 1] == grids[i - 1].values.size()) index[--i] = 0;
      if (i == 0) break;
    }
  }
  return cells;
}

std::vector<EvalTarget> resolve_eval_targets(const std::vector<std::string>& items, const std::string& splits_dir) {
  TDDM_CHECK(!items.empty(), "sweep: give --eval SPLITS_OR_FILES (split names such as val14, or scenario files)");
  std::vector<EvalTarget> out;
  for (const auto& item : items) {
    if (file_exists(item)) {
      out.push_back({fs::path(item).stem().string() == "scenarios" ? fs::path(item).parent_path().filename().string()
                                                                   : fs::path(item).stem().string(),
                     item});
      continue;
    }
    const std::string file = (fs::path(splits_dir) / item / "scenarios.h5").string();
    TDDM_CHECK(file_exists(file), "sweep: --eval '", item, "' is neither a file nor a split built in ", splits_dir,
               " (tddm split --name ", item, " --out ", (fs::path(splits_dir) / item).string(), ")");
    out.push_back({item, file});
  }
  for (auto& t : out) t.scenarios = data::ScenarioFile(t.file).size();
  return out;
}

std::string fnv1a_hex(const std::string& text) {
  uint64_t h = 14695981039346656037ull;
  for (unsigned char c : text) h = (h ^ c) * 1099511628211ull;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", (unsigned long long)h);
  return buf;
}

std::string training_hash(const json& resolved) {
  json j = resolved;
  for (const char* k : {"out", "threads", "time_limit_s", "inference"}) j.erase(k);
  return fnv1a_hex(j.dump());
}

std::vector<json> read_ledger(const std::string& path) {
  std::vector<json> lines;
  if (!file_exists(path)) return lines;
  const std::string text = read_text(path);
  size_t start = 0, number = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    const bool torn = end == std::string::npos;
    if (torn) end = text.size();
    const std::string line = text.substr(start, end - start);
    ++number;
    start = end + 1;
    if (line.empty()) continue;
    try {
      lines.push_back(json::parse(line));
    } catch (const json::exception&) {
      TDDM_CHECK(torn, path, ": line ", number, " is not JSON (only a torn last line is skipped)");
      std::fprintf(stderr, "%s: skipping the torn last line %zu (a killed write)\n", path.c_str(), number);
    }
  }
  return lines;
}

// One write(2) of the whole line to a file opened with O_APPEND: lines of concurrent writers on a
// local file system do not interleave, and a killed writer leaves at most a torn last line.
void append_ledger(const std::string& path, const json& line) {
  const std::string text = line.dump() + "\n";
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  TDDM_CHECK(fd >= 0, path, ": cannot open the ledger for appending");
  const ssize_t n = ::write(fd, text.data(), text.size());
  const bool synced = ::fsync(fd) == 0;
  ::close(fd);
  TDDM_CHECK(n == ssize_t(text.size()) && synced, path, ": could not append a ledger line");
}

}  // namespace tddm::sweep
