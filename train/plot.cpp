// The loss curve of a run as SVG: training and validation loss (log scale) and validation ADE against
// the step, from metrics.jsonl. No plotting library needed on a fresh machine.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "train/trainer.h"
#include "util/config.h"
#include "util/files.h"

namespace tddm::train {

namespace {

struct Series {
  std::string name, colour;
  std::vector<std::pair<double, double>> points;
};

// One panel: series against the step in a w x h box at (x0, y0).
std::string panel(const std::vector<Series>& series, double x0, double y0, double w, double h, bool log_y,
                  const std::string& title) {
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  for (const auto& s : series)
    for (auto [x, y] : s.points) {
      if (log_y && y <= 0) continue;
      const double yy = log_y ? std::log10(y) : y;
      xmin = std::min(xmin, x), xmax = std::max(xmax, x), ymin = std::min(ymin, yy), ymax = std::max(ymax, yy);
    }
  std::ostringstream o;
  o << "<rect x='" << x0 << "' y='" << y0 << "' width='" << w << "' height='" << h << "' fill='none' stroke='#999'/>\n";
  o << "<text x='" << x0 + 4 << "' y='" << y0 - 6 << "' font-size='13'>" << title << "</text>\n";
  if (xmin > xmax) return o.str();
  if (xmax == xmin) xmax = xmin + 1;
  if (ymax == ymin) ymax = ymin + 1;
  auto X = [&](double x) { return x0 + (x - xmin) / (xmax - xmin) * w; };
  auto Y = [&](double y) { return y0 + h - ((log_y ? std::log10(y) : y) - ymin) / (ymax - ymin) * h; };
  int row = 0;
  for (const auto& s : series) {
    o << "<polyline fill='none' stroke='" << s.colour << "' stroke-width='1.5' points='";
    for (auto [x, y] : s.points)
      if (!log_y || y > 0) o << X(x) << "," << Y(y) << " ";
    o << "'/>\n<text x='" << x0 + w - 150 << "' y='" << y0 + 16 + 14 * row++ << "' font-size='11' fill='" << s.colour
      << "'>" << s.name << "</text>\n";
  }
  auto label = [&](double v) { return log_y ? std::pow(10.0, v) : v; };
  o << "<text x='" << x0 - 4 << "' y='" << y0 + 10 << "' font-size='10' text-anchor='end'>" << label(ymax) << "</text>\n";
  o << "<text x='" << x0 - 4 << "' y='" << y0 + h << "' font-size='10' text-anchor='end'>" << label(ymin) << "</text>\n";
  o << "<text x='" << x0 << "' y='" << y0 + h + 14 << "' font-size='10'>" << xmin << "</text>\n";
  o << "<text x='" << x0 + w << "' y='" << y0 + h + 14 << "' font-size='10' text-anchor='end'>step " << xmax << "</text>\n";
  return o.str();
}

}  // namespace

void plot_metrics(const std::string& metrics_jsonl, const std::string& svg_path) {
  if (!file_exists(metrics_jsonl)) return;
  Series train{"train loss", "#1f77b4"}, val{"val loss", "#d62728"}, top{"val ADE (top anchor)", "#2ca02c"},
      best{"val minADE (all anchors)", "#9467bd"};
  std::istringstream in(read_text(metrics_jsonl));
  std::string line;
  for (int64_t number = 1; std::getline(in, line); ++number) {
    if (line.empty()) continue;
    const json j = parse_json_line(line, metrics_jsonl, number);
    const double step = j.value("step", 0.0);
    if (j.contains("train_loss")) train.points.push_back({step, j["train_loss"].get<double>()});
    if (j.contains("val_loss")) val.points.push_back({step, j["val_loss"].get<double>()});
    if (j.contains("val_top_ade")) top.points.push_back({step, j["val_top_ade"].get<double>()});
    if (j.contains("val_min_ade")) best.points.push_back({step, j["val_min_ade"].get<double>()});
  }
  std::string svg = "<svg xmlns='http://www.w3.org/2000/svg' width='900' height='360' font-family='sans-serif' "
                    "style='background:#fff'>\n";
  svg += panel({train, val}, 60, 30, 360, 280, true, "loss (log scale)");
  svg += panel({top, best}, 500, 30, 360, 280, false, "validation displacement error (m)");
  svg += "</svg>\n";
  write_text_atomic(svg_path, svg);
}

}  // namespace tddm::train
