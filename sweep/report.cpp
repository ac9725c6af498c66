// results.md and plot.svg of a sweep's ledger: per cell, target and mode the mean over seeds with its
// t interval, the per-scenario bootstrap of the seed-averaged scores, and the paired difference
// against the baseline cell on the same seeds and scenarios.
#include <algorithm>
#include <array>
#include <cmath>
#include <map>

#include "sim/bootstrap.h"
#include "sweep/sweep.h"
#include "util/error.h"
#include "util/files.h"

namespace tddm::sweep {

using json = nlohmann::json;

namespace {

// Two-sided 95 % Student t quantiles for 1..30 degrees of freedom; 1.96 beyond.
double t95(int df) {
  static const double q[] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                             2.201,  2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
                             2.080,  2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042};
  return df >= 1 && df <= 30 ? q[df - 1] : 1.96;
}

// The seeds' lines of one cell for one target and mode: seed -> per-scenario scores (0-1).
using SeedScores = std::map<uint64_t, std::vector<double>>;

struct Series {
  std::string target, mode;
};

std::string fmt(double v) { return cat(std::round(v * 100) / 100); }
std::string interval(double lo, double hi) { return cat("[", fmt(lo), ", ", fmt(hi), "]"); }

// Per-scenario mean over the seeds present in `seeds` (all of equal length).
std::vector<double> seed_mean(const SeedScores& s, const std::vector<uint64_t>& seeds) {
  std::vector<double> m;
  for (uint64_t seed : seeds) {
    const auto& v = s.at(seed);
    if (m.empty()) m.assign(v.size(), 0.0);
    for (size_t i = 0; i < v.size(); ++i) m[i] += v[i] / double(seeds.size());
  }
  return m;
}

// Each seed's mean score (0-100), their mean and the half-width of its 95 % t interval (0 for one seed).
struct SeedSummary {
  std::vector<uint64_t> seeds;
  std::vector<double> means;
  double mean = 0, half = 0;
};
SeedSummary summarize_seeds(const SeedScores& s) {
  SeedSummary out;
  for (const auto& [seed, v] : s) {
    double m = 0;
    for (double x : v) m += x;
    out.seeds.push_back(seed);
    out.means.push_back(100 * m / double(std::max<size_t>(1, v.size())));
  }
  const double n = double(out.means.size());
  double var = 0;
  for (double m : out.means) out.mean += m / n;
  for (double m : out.means) var += (m - out.mean) * (m - out.mean) / std::max(1.0, n - 1);
  if (out.means.size() > 1) out.half = t95(int(out.means.size()) - 1) * std::sqrt(var / n);
  return out;
}

struct CellRow {
  std::string name;
  std::map<std::string, SeedScores> by_series;  // "target/mode" -> seeds
};

std::string series_key(const Series& s) { return s.target + " " + s.mode; }

std::string plot_svg(const std::vector<CellRow>& rows, const std::vector<Series>& series) {
  const double W = 720, H = 360, left = 60, right = 20, top = 20, bottom = 90;
  double lo = 100, hi = 0;
  std::vector<std::vector<std::array<double, 3>>> pts(series.size());  // mean, lo, hi per cell (nan: none)
  for (size_t s = 0; s < series.size(); ++s)
    for (const auto& r : rows) {
      std::array<double, 3> p{NAN, NAN, NAN};
      auto it = r.by_series.find(series_key(series[s]));
      if (it != r.by_series.end() && !it->second.empty()) {
        const SeedSummary ss = summarize_seeds(it->second);
        p = {ss.mean, ss.mean - ss.half, ss.mean + ss.half};
        lo = std::min(lo, p[1]), hi = std::max(hi, p[2]);
      }
      pts[s].push_back(p);
    }
  if (lo > hi) lo = 0, hi = 100;
  lo = std::max(0.0, std::floor(lo / 5) * 5 - 5), hi = std::min(100.0, std::ceil(hi / 5) * 5 + 5);
  const size_t n = rows.size();
  auto X = [&](size_t i) { return left + (W - left - right) * (n > 1 ? double(i) / double(n - 1) : 0.5); };
  auto Y = [&](double v) { return top + (H - top - bottom) * (hi - v) / (hi - lo); };
  static const char* colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
  std::string svg = cat("<svg xmlns='http://www.w3.org/2000/svg' width='", W, "' height='", H, "' font-family='sans-serif' font-size='11'>\n");
  svg += cat("<rect width='100%' height='100%' fill='white'/>\n");
  for (double v = lo; v <= hi + 1e-9; v += 5)
    svg += cat("<line x1='", left, "' x2='", W - right, "' y1='", Y(v), "' y2='", Y(v), "' stroke='#ddd'/><text x='", left - 6,
               "' y='", Y(v) + 4, "' text-anchor='end'>", v, "</text>\n");
  for (size_t i = 0; i < n; ++i)
    svg += cat("<text transform='translate(", X(i), ",", H - bottom + 12, ") rotate(30)'>", rows[i].name, "</text>\n");
  for (size_t s = 0; s < series.size(); ++s) {
    const char* c = colors[s % 6];
    std::string path;
    for (size_t i = 0; i < n; ++i) {
      const auto& p = pts[s][i];
      if (std::isnan(p[0])) continue;
      path += cat(path.empty() ? "M" : " L", X(i), " ", Y(p[0]));
      svg += cat("<line x1='", X(i), "' x2='", X(i), "' y1='", Y(p[1]), "' y2='", Y(p[2]), "' stroke='", c, "'/>");
      svg += cat("<circle cx='", X(i), "' cy='", Y(p[0]), "' r='3' fill='", c, "'/>\n");
    }
    if (!path.empty()) svg += cat("<path d='", path, "' fill='none' stroke='", c, "'/>\n");
    svg += cat("<text x='", left + 8, "' y='", top + 14 * double(s + 1), "' fill='", c, "'>", series_key(series[s]),
               " (mean over seeds, 95 % t interval)</text>\n");
  }
  svg += cat("<text x='14' y='", top + (H - top - bottom) / 2, "' transform='rotate(-90 14 ", top + (H - top - bottom) / 2,
             ")' text-anchor='middle'>closed-loop score</text>\n</svg>\n");
  return svg;
}

}  // namespace

void write_report(const std::vector<json>& ledger, const std::vector<Cell>& cells, const std::string& baseline,
                  const std::string& dir) {
  std::vector<CellRow> rows;
  std::map<std::string, size_t> row_of;
  for (const auto& c : cells) row_of.emplace(c.name, rows.size()), rows.push_back({c.name, {}});
  std::vector<Series> series;
  int other_versions = 0;
  for (const auto& l : ledger) {
    if (l.value("numerics_version", "") != kNumericsVersion) {
      ++other_versions;
      continue;
    }
    const std::string name = l.at("cell");
    if (!row_of.count(name)) row_of.emplace(name, rows.size()), rows.push_back({name, {}});
    for (const auto& [target, modes] : l.at("evals").items())
      for (const auto& [mode, e] : modes.items()) {
        const Series s{target, mode};
        if (std::none_of(series.begin(), series.end(), [&](const Series& x) { return series_key(x) == series_key(s); }))
          series.push_back(s);
        rows[row_of[name]].by_series[series_key(s)][l.at("seed").get<uint64_t>()] =
            e.at("scenario_scores").get<std::vector<double>>();
      }
  }
  const std::string base = baseline.empty() && !rows.empty() ? rows[0].name : baseline;
  std::string md = "# Sweep results\n\nWritten by `tddm sweep` from `ledger.jsonl` (numerics version ";
  md += cat(kNumericsVersion, "). Score: closed-loop score (0-100). **mean** over training seeds with its 95 % t interval; ",
            "**scenario bootstrap**: percentile bootstrap over scenarios of the seed-averaged scores; **vs ", base,
            "**: the paired difference against that cell on the seeds both have, bootstrap over scenarios.\n");
  if (other_versions > 0) md += cat("\n", other_versions, " ledger lines of other numerics versions are not pooled here.\n");
  for (const auto& s : series) {
    md += cat("\n## ", s.target, ", ", s.mode, "\n\n| cell | seeds | mean | 95 % interval (seeds) | scenario bootstrap | vs ",
              base, " |\n| --- | --- | --- | --- | --- | --- |\n");
    const SeedScores* base_scores = nullptr;
    for (const auto& r : rows)
      if (r.name == base && r.by_series.count(series_key(s))) base_scores = &r.by_series.at(series_key(s));
    for (const auto& r : rows) {
      auto it = r.by_series.find(series_key(s));
      if (it == r.by_series.end()) continue;
      const SeedScores& sc = it->second;
      const SeedSummary ss = summarize_seeds(sc);
      const std::vector<uint64_t>& seeds = ss.seeds;
      std::vector<double> pooled = seed_mean(sc, seeds);
      for (double& x : pooled) x *= 100;
      const auto boot = sim::bootstrap_mean_ci(pooled);
      std::string diff = "-";
      if (base_scores && r.name != base) {
        std::vector<uint64_t> common;
        for (uint64_t seed : seeds)
          if (base_scores->count(seed) && base_scores->at(seed).size() == sc.at(seed).size()) common.push_back(seed);
        if (!common.empty()) {
          const auto a = seed_mean(sc, common), b = seed_mean(*base_scores, common);
          std::vector<double> d(a.size());
          double md_ = 0;
          for (size_t i = 0; i < a.size(); ++i) d[i] = 100 * (a[i] - b[i]), md_ += d[i] / double(a.size());
          const auto ci = sim::bootstrap_mean_ci(d);
          diff = cat(md_ >= 0 ? "+" : "", fmt(md_), " ", interval(ci[0], ci[1]), " (", common.size(), " seeds)");
        }
      }
      md += cat("| ", r.name, " | ", ss.means.size(), " | ", fmt(ss.mean), " | ",
                ss.means.size() > 1 ? interval(ss.mean - ss.half, ss.mean + ss.half) : std::string("-"), " | ",
                interval(boot[0], boot[1]),
                " | ", diff, " |\n");
    }
  }
  md += "\n![](plot.svg)\n";
  write_text_atomic(dir + "/results.md", md);
  write_text_atomic(dir + "/plot.svg", plot_svg(rows, series));
}

}  // namespace tddm::sweep
