// The HTML report, its SVG charts and the Chrome trace export.
#include "parz/analysis/html_report.hpp"
#include "parz/base/error.hpp"

#include "parz/analysis/report.hpp"
#include "parz/analysis/run_check.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

namespace parz::analysis {
namespace {
using nlohmann::json;

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string fmt(double v, int prec = 3) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

double num(const json& j, const char* k, double def = 0) {
  return j.contains(k) && j[k].is_number() ? j[k].get<double>() : def;
}

std::string label(const json& r) {
  const std::string p = r.value("params", "");
  return r.value("policy", "?") + (p.empty() ? "" : ":" + p);
}

/// Colour ramp for t in [0, 1]: dark blue -> yellow (viridis-like, by hand).
std::string ramp(double t) {
  t = t >= 0 ? std::min(t, 1.0) : 0.0;  // NaN too
  const int r = static_cast<int>(68 + t * (253 - 68)), g = static_cast<int>(1 + t * (231 - 1)),
            b = static_cast<int>(84 + t * (37 - 84));
  char buf[16];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", r, g, b);
  return buf;
}

const char* kPalette[] = {"#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f",
                          "#edc948", "#b07aa1", "#ff9da7", "#9c755f", "#bab0ac"};

/// "scene S, image WxH": what a study is of.
std::string scene_and_image(const json& r) {
  std::string image = "?";
  if (r.contains("image"))
    image = std::to_string(static_cast<long long>(num(r["image"], "width"))) + "x" +
            std::to_string(static_cast<long long>(num(r["image"], "height")));
  return "scene " + r.value("scene", std::string("?")) + ", image " + image;
}

/// The group a run is compared within: its scene, image size, tiling and mode. Runs of
/// different groups are never merged into one curve or table.
std::string facet_of(const json& r) {
  return scene_and_image(r) + ", tiles " + r.value("tiles", std::string("?")) + ", " +
         r.value("mode", std::string("real"));
}

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n == 0 ? 0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// One group's answer first: a table of policy x P with each cell's rank and its makespan
/// over the common bound (the median over repeats, min..max beside it), the best of each P
/// in bold, and a line per P saying who wins, by how much over the next, and what binds.
/// Records without a common bound (older files) are ranked by makespan.
std::string winners_html(const std::string& facet, const std::vector<const json*>& group) {
  const bool bounded =
      std::all_of(group.begin(), group.end(), [](const json* r) { return r->contains("common_bound_s"); });
  std::vector<std::string> labels;
  std::map<int, std::map<std::string, std::vector<double>>> cells;  // P -> label -> values
  std::map<int, std::map<std::string, std::string>> binds;
  for (const json* r : group) {
    const std::string l = label(*r);
    if (std::find(labels.begin(), labels.end(), l) == labels.end()) labels.push_back(l);
    const int p = static_cast<int>(num(*r, "threads", 1));
    cells[p][l].push_back(bounded ? num(*r, "makespan_over_common_bound") : 1e3 * num(*r, "makespan_s"));
    binds[p][l] = r->value("bound_binds", std::string());
  }
  // within a group a policy is named alone unless two of its parameter sets ran
  std::map<std::string, std::set<std::string>> variants;
  for (const json* r : group) variants[r->value("policy", std::string("?"))].insert(label(*r));
  std::map<std::string, std::string> shown;
  for (const json* r : group)
    shown[label(*r)] =
        variants[r->value("policy", std::string("?"))].size() == 1 ? r->value("policy", std::string("?")) : label(*r);
  std::ostringstream s;
  s << "<section class=\"facet\"><h3>" << esc(facet) << " (" << group.size() << (group.size() == 1 ? " run" : " runs")
    << ")</h3>";
  s << "<p>"
    << (bounded ? "Each cell: the rank at that P, then makespan over the tiling's common bound (1 would be "
                  "perfect; median over repeats, their range beside it); the best of each P in bold."
                : "These records carry no common bound (older files): each cell is the rank and the makespan in ms.")
    << "</p><table class=\"winners\"><tr><th>policy</th>";
  for (const auto& [p, by_label] : cells) s << "<th>P = " << p << "</th>";
  s << "</tr>";
  std::map<int, std::vector<std::pair<double, std::string>>> ranked;
  for (const auto& [p, by_label] : cells) {
    for (const auto& [l, v] : by_label) ranked[p].push_back({median_of(v), l});
    std::sort(ranked[p].begin(), ranked[p].end());
  }
  for (const auto& l : labels) {
    s << "<tr><td class=\"l\" title=\"" << esc(l) << "\">" << esc(shown[l]) << "</td>";
    for (const auto& [p, by_label] : cells) {
      const auto it = by_label.find(l);
      if (it == by_label.end()) {
        s << "<td>-</td>";
        continue;
      }
      const double m = median_of(it->second);
      std::size_t rank = 1;
      while (rank <= ranked[p].size() && ranked[p][rank - 1].second != l) ++rank;
      const bool best = rank == 1;
      s << "<td>" << (best ? "<b>" : "") << rank << ". " << fmt(m) << (best ? "</b>" : "");
      if (it->second.size() > 1) {
        const auto [lo, hi] = std::minmax_element(it->second.begin(), it->second.end());
        s << " <small>(" << fmt(*lo) << ".." << fmt(*hi) << ")</small>";
      }
      s << "</td>";
    }
    s << "</tr>";
  }
  s << "</table><ul class=\"verdicts\">";
  for (const auto& [p, order] : ranked) {
    const std::string& win = order.front().second;
    s << "<li>at " << p << (p == 1 ? " worker " : " workers ") << esc(shown[win]);
    if (order.size() > 1)
      s << " wins by " << fmt(order[1].first / std::max(order.front().first, 1e-300), 2) << "x over "
        << esc(shown[order[1].second]);
    else s << " is the only policy run";
    const std::string& b = binds[p][win];
    if (bounded && !b.empty()) s << "; the " << (b == "work/P" ? "work over P" : "indivisible unit") << " binds";
    s << "</li>";
  }
  s << "</ul>";
  return s.str();
}

/// Across tilings: for each scene, image and mode run at two tilings or more, the study's
/// bound at each P is the least common bound over its tilings, min over T of max(work_T / P,
/// indivisible_T): no run of any of them beats it (docs/thesis.md uses the least work over P,
/// which this is wherever the work binds). Each cell: the policy's best median makespan over
/// that bound, and the tiling it came from. Empty when no group has two tilings.
std::string study_html(const std::vector<json>& runs) {
  struct Study {
    std::map<std::string, std::pair<double, double>> tilings;  // tiling -> (work, indivisible)
    std::map<int, std::map<std::string, std::map<std::string, std::vector<double>>>>
        makespans;  // P -> label -> tiling -> s
  };
  std::map<std::string, Study> studies;
  for (const auto& r : runs) {
    if (!r.contains("tiling_work_s") || !r.contains("indivisible_s")) continue;
    Study& st = studies[scene_and_image(r) + ", " + r.value("mode", std::string("real"))];
    const std::string t = r.value("tiles", std::string("?"));
    st.tilings.try_emplace(t, num(r, "tiling_work_s"), num(r, "indivisible_s"));
    st.makespans[static_cast<int>(num(r, "threads", 1))][label(r)][t].push_back(num(r, "makespan_s"));
  }
  std::ostringstream s;
  for (const auto& [name, st] : studies) {
    if (st.tilings.size() < 2) continue;
    s << "<section class=\"facet\"><h3>" << esc(name) << ": across " << st.tilings.size()
      << " tilings</h3><p>Each cell: the "
      << "policy's best makespan over the study's bound (the least common bound of its tilings at that P: no run of "
         "any "
         "of them beats it), then the tiling it came from; the best of each P in bold.</p><table class=\"winners\"><tr>"
         "<th>policy</th>";
    std::set<std::string> labels;
    for (const auto& [p, by_label] : st.makespans) {
      s << "<th>P = " << p << "</th>";
      for (const auto& [l, v] : by_label) labels.insert(l);
    }
    s << "</tr>";
    std::map<int, double> best_of_p;
    std::map<int, std::map<std::string, std::pair<double, std::string>>> cell;  // P -> label -> (ratio, tiling)
    for (const auto& [p, by_label] : st.makespans) {
      double bound = -1;
      for (const auto& [t, wi] : st.tilings) {
        const double b = std::max(wi.first / p, wi.second);
        bound = bound < 0 ? b : std::min(bound, b);
      }
      for (const auto& [l, by_tiling] : by_label)
        for (const auto& [t, v] : by_tiling) {
          const double ratio = median_of(v) / std::max(bound, 1e-300);
          auto it = cell[p].find(l);
          if (it == cell[p].end() || ratio < it->second.first) cell[p][l] = {ratio, t};
          best_of_p[p] = best_of_p.count(p) ? std::min(best_of_p[p], ratio) : ratio;
        }
    }
    for (const auto& l : labels) {
      s << "<tr><td class=\"l\">" << esc(l) << "</td>";
      for (const auto& [p, by_label] : st.makespans) {
        const auto it = cell[p].find(l);
        if (it == cell[p].end()) {
          s << "<td>-</td>";
          continue;
        }
        const bool best = it->second.first == best_of_p[p];
        s << "<td>" << (best ? "<b>" : "") << fmt(it->second.first) << (best ? "</b>" : "") << " <small>"
          << esc(it->second.second) << "</small></td>";
      }
      s << "</tr>";
    }
    s << "</table></section>";
  }
  return s.str();
}

/// A modelled run's errors: "fit 3.1%, 9.8%; held out 4.2%, 23.5%" (or "not measured").
std::string model_text(const json& r) {
  if (r.value("mode", "real") == "real") return "-";
  if (!r.contains("model") || !r["model"].is_object()) return "unknown";
  const json& m = r["model"];
  std::string s;
  if (m.contains("kind") && m["kind"].is_string()) s += m["kind"].get<std::string>() + " model; ";
  s += "fit " + fmt(100 * num(m, "fit_median_rel_err"), 1) + "%, " + fmt(100 * num(m, "fit_p90_rel_err"), 1) + "%; ";
  if (m.contains("probes") && m["probes"].is_array()) {  // the held-out probes of the profile itself
    s += "probes";
    for (const auto& g : m["probes"])
      s += " " + g.value("group", std::string("?")) + " " + fmt(100 * num(g, "median_rel_err"), 1) + "%, " +
           fmt(100 * num(g, "p90_rel_err"), 1) + "%;";
    if (m.contains("probe_score") && m["probe_score"].is_number() && m["probe_score"].get<double>() > 1)
      s += " past the goal;";
    s += " ";
  }
  s += m.contains("synchronisation") && m["synchronisation"].is_object() ? "synchronisation charged; "
                                                                         : "synchronisation not charged; ";
  if (!m.contains("held_out") || !m["held_out"].is_object()) return s + "validated: not measured";
  const json& h = m["held_out"];
  s += "held out " + fmt(100 * num(h, "worst_median_rel_err"), 1) + "%, " + fmt(100 * num(h, "worst_p90_rel_err"), 1) +
       "% (worst of " + std::to_string(static_cast<long long>(num(h, "tilings"))) + " tilings)";
  if (!h.value("warning", "").empty()) s += ", past the goal";
  return s;
}

}  // namespace

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < in.size(); i += 3) {
    const unsigned a = static_cast<unsigned char>(in[i]);
    const unsigned b = i + 1 < in.size() ? static_cast<unsigned char>(in[i + 1]) : 0;
    const unsigned c = i + 2 < in.size() ? static_cast<unsigned char>(in[i + 2]) : 0;
    const unsigned v = a << 16 | b << 8 | c;
    out += t[v >> 18 & 63];
    out += t[v >> 12 & 63];
    out += i + 1 < in.size() ? t[v >> 6 & 63] : '=';
    out += i + 2 < in.size() ? t[v & 63] : '=';
  }
  return out;
}

namespace {
// The drawings of a record already checked (check_run_record): the public functions check
// first, html_report checks every run once and draws with these.
/// `span_s`: the time the axis spans (a group's longest chosen run, so that its charts share
/// one scale); at least the run's own makespan.
std::string gantt_checked(const json& run, double span_s = 0) {
  const int workers = static_cast<int>(num(run, "threads", 1));
  const double span = std::max({num(run, "makespan_s"), span_s, 1e-12});
  const int lane = workers > 64 ? 3 : workers > 16 ? 8 : 18, left = 70, width = 760;
  const int height = lane * workers + 40;
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"gantt\" width=\"" << left + width + 10 << "\" height=\""
    << height << "\" role=\"img\"><title>Gantt chart: " << esc(label(run)) << ", " << workers << " workers</title>";
  s << "<rect x=\"" << left << "\" y=\"0\" width=\"" << width << "\" height=\"" << lane * workers
    << "\" fill=\"#eeeeee\"/>";  // idle shows as grey
  if (run.contains("tasks"))
    for (const auto& t : run["tasks"]) {
      const int w = t.value("worker", 0);
      const double a = num(t, "start_s"), b = num(t, "end_s");
      const double x = left + width * a / span, bw = std::max(0.5, width * (b - a) / span);
      const auto& r = t["rect"];
      s << "<rect class=\"task\" x=\"" << fmt(x, 2) << "\" y=\"" << w * lane + 1 << "\" width=\"" << fmt(bw, 2)
        << "\" height=\"" << std::max(1, lane - 2) << "\" fill=\""
        << kPalette[(r[0].get<int>() / 7 + r[1].get<int>() / 5) % 10]
        << "\" stroke=\"#333\" stroke-width=\"0.3\"><title>worker " << w << ", rect [" << r[0] << "," << r[1] << ","
        << r[2] << "," << r[3] << "), " << fmt(1e3 * (b - a)) << " ms</title></rect>";
    }
  if (run.contains("events"))
    for (const auto& e : run["events"]) {
      const std::string k = e.value("kind", "");
      const double x = left + width * num(e, "t_s") / span;
      const int y = e.value("worker", 0) * lane;
      const char* col = k == "split" ? "#d62728" : k == "steal" ? "#111111" : "#2ca02c";
      s << "<path class=\"event " << esc(k) << "\" d=\"M" << fmt(x, 2) << " " << y << " l3 -4 l-6 0 z\" fill=\"" << col
        << "\"><title>" << esc(k) << "</title></path>";
    }
  const int per_rank = std::max(1, static_cast<int>(num(run, "threads_per_rank", workers)));
  const bool ranked = run.contains("threads_per_rank");  // lanes by rank and thread
  if (lane >= 8)
    for (int w = 0; w < workers; ++w) {
      s << "<text x=\"" << left - 6 << "\" y=\"" << w * lane + lane * 0.7 << "\" font-size=\"" << std::min(11, lane)
        << "\" text-anchor=\"end\">";
      if (ranked) s << "r" << w / per_rank << " t" << w % per_rank;
      else s << "w" << w;
      s << "</text>";
    }
  if (ranked && per_rank < workers)  // a line between ranks
    for (int w = per_rank; w < workers; w += per_rank)
      s << "<line class=\"rank\" x1=\"" << left << "\" x2=\"" << left + width << "\" y1=\"" << w * lane << "\" y2=\""
        << w * lane << "\" stroke=\"#444\" stroke-width=\"1\"/>";
  s << "<text x=\"" << left << "\" y=\"" << lane * workers + 16 << "\" font-size=\"11\">0</text>";
  s << "<text x=\"" << left + width << "\" y=\"" << lane * workers + 16 << "\" font-size=\"11\" text-anchor=\"end\">"
    << fmt(1e3 * span) << " ms</text>";
  // the legend: what a bar, the grey and each mark mean
  const int ly = lane * workers + 24;
  s << "<g class=\"legend\" font-size=\"11\"><rect x=\"" << left << "\" y=\"" << ly
    << "\" width=\"12\" height=\"9\" fill=\"" << kPalette[0] << "\" stroke=\"#333\" stroke-width=\"0.3\"/><text x=\""
    << left + 16 << "\" y=\"" << ly + 9
    << "\">a task (colour: its tile, neighbours differ; hover: rect and time)</text><rect x=\"" << left + 390
    << "\" y=\"" << ly
    << "\" width=\"12\" height=\"9\" fill=\"#eeeeee\" stroke=\"#999\" stroke-width=\"0.3\"/><text x=\"" << left + 406
    << "\" y=\"" << ly + 9 << "\">idle</text>";
  const std::pair<const char*, const char*> marks[] = {
      {"split", "#d62728"}, {"steal", "#111111"}, {"share", "#2ca02c"}};
  int mx = left + 450;
  for (const auto& [name, colour] : marks) {
    s << "<path d=\"M" << mx + 6 << " " << ly + 9 << " l3 -8 l-6 0 z\" fill=\"" << colour << "\"/><text x=\"" << mx + 14
      << "\" y=\"" << ly + 9 << "\">" << name << "</text>";
    mx += 60;
  }
  s << "</g></svg>";
  return s.str();
}

std::string heatmap_checked(const json& run, const std::string& png) {
  const int w = run.contains("image") ? run["image"].value("width", 1) : 1;
  const int h = run.contains("image") ? run["image"].value("height", 1) : 1;
  const double scale = 420.0 / std::max(w, h);
  // cost per pixel of each rendered rect (its task time over its area), so split pieces compare
  double hi = 0;
  if (run.contains("tasks"))
    for (const auto& t : run["tasks"]) {
      const auto& r = t["rect"];
      const double area =
          std::max(1.0, double(r[2].get<int>() - r[0].get<int>()) * (r[3].get<int>() - r[1].get<int>()));
      hi = std::max(hi, std::max(0.0, num(t, "end_s") - num(t, "start_s")) / area);  // a task without its end: 0
    }
  std::ostringstream s;
  // the heat map, its colour bar beside it, and the rendered image beside that (when given)
  const double map_w = w * scale, bar_x = map_w + 16, image_x = bar_x + 96;
  const double total_w = png.empty() ? bar_x + 96 : image_x + map_w;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"heatmap\" width=\"" << fmt(total_w, 0) << "\" height=\""
    << fmt(h * scale + 30, 0) << "\" role=\"img\"><title>tile cost heat map: " << esc(label(run)) << "</title>";
  s << "<rect x=\"0\" y=\"0\" width=\"" << fmt(w * scale, 1) << "\" height=\"" << fmt(h * scale, 1)
    << "\" fill=\"#000\"/>";
  if (!png.empty())
    s << "<image x=\"0\" y=\"0\" width=\"" << fmt(w * scale, 1) << "\" height=\"" << fmt(h * scale, 1)
      << "\" href=\"data:image/png;base64," << base64(png) << "\"/>";
  if (run.contains("tasks"))
    for (const auto& t : run["tasks"]) {
      const auto& r = t["rect"];
      const int x0 = r[0], y0 = r[1], x1 = r[2], y1 = r[3];
      const double d = std::max(0.0, num(t, "end_s") - num(t, "start_s"));
      const double v = hi > 0 ? std::sqrt(d / std::max(1.0, double(x1 - x0) * (y1 - y0)) / hi) : 0;
      s << "<rect class=\"cell\" x=\"" << fmt(x0 * scale, 1) << "\" y=\"" << fmt(y0 * scale, 1) << "\" width=\""
        << fmt((x1 - x0) * scale, 1) << "\" height=\"" << fmt((y1 - y0) * scale, 1) << "\" fill=\"" << ramp(v)
        << "\" fill-opacity=\"" << (png.empty() ? "0.9" : "0.55") << "\" stroke=\"#fff\" stroke-width=\"0.2\"><title>["
        << x0 << "," << y0 << "," << x1 << "," << y1 << "): " << fmt(1e3 * d) << " ms, worker " << t.value("worker", 0)
        << "</title></rect>";
    }
  // the colour bar: the ramp bottom (0) to top (the costliest pixel), labelled in microseconds
  // per pixel at the values the square-root scale puts at 0, 1/4, 1/2, 3/4 and the top
  const double bar_h = std::max(60.0, h * scale - 10);
  s << "<g class=\"colourbar\"><title>task time per pixel, microseconds (square-root scale)</title>";
  constexpr int kSteps = 32;
  for (int i = 0; i < kSteps; ++i)
    s << "<rect x=\"" << fmt(bar_x, 1) << "\" y=\"" << fmt(5 + bar_h * (kSteps - 1 - i) / kSteps, 2)
      << "\" width=\"14\" height=\"" << fmt(bar_h / kSteps + 0.5, 2) << "\" fill=\"" << ramp((i + 0.5) / kSteps)
      << "\"/>";
  for (double v : {0.0, 0.25, 0.5, 0.75, 1.0})
    s << "<text x=\"" << fmt(bar_x + 18, 1) << "\" y=\"" << fmt(5 + bar_h * (1 - v) + 4, 1) << "\" font-size=\"10\">"
      << fmt(1e6 * hi * v * v, 2) << " us/px</text>";
  s << "</g>";
  if (!png.empty())
    s << "<image class=\"rendered\" x=\"" << fmt(image_x, 1) << "\" y=\"0\" width=\"" << fmt(map_w, 1) << "\" height=\""
      << fmt(h * scale, 1) << "\" href=\"data:image/png;base64," << base64(png)
      << "\"><title>the rendered image</title></image>";
  s << "<text x=\"0\" y=\"" << fmt(h * scale + 18, 0)
    << "\" font-size=\"11\">colour: task time per pixel (square-root scale; the bar in microseconds per pixel), "
       "yellow = costliest"
    << (png.empty() ? "" : "; the rendered image on the right") << "</text></svg>";
  return s.str();
}

std::string curves_checked(const std::vector<const json*>& runs, const std::string& metric) {
  // per policy label: P -> value (speedup = work / makespan, efficiency as reported)
  std::map<std::string, std::map<int, double>> series;
  int pmax = 1;
  double vmax = 1.0;  // efficiency tops at 1; speedup grows from 1
  for (const json* rp : runs) {
    const json& r = *rp;
    const int p = static_cast<int>(num(r, "threads", 1));
    const double mk = num(r, "makespan_s");
    const double v = metric == "efficiency" ? num(r, "efficiency") : (mk > 0 ? num(r, "work_s") / mk : 0);
    series[label(r)][p] = v;
    pmax = std::max(pmax, p);
    vmax = std::max(vmax, v);
  }
  const int left = 60, top = 10, W = 560, H = 300;
  const double lx = std::log2(double(std::max(pmax, 2)));
  auto X = [&](int p) { return left + W * std::log2(double(p)) / lx; };
  auto Y = [&](double v) { return top + H - H * v / vmax; };
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"curves " << esc(metric) << "\" width=\"" << left + W + 260
    << "\" height=\"" << top + H + 40 << "\" role=\"img\"><title>" << esc(metric) << " against workers</title>";
  s << "<rect x=\"" << left << "\" y=\"" << top << "\" width=\"" << W << "\" height=\"" << H
    << "\" fill=\"none\" stroke=\"#999\"/>";
  for (int p = 1; p <= pmax; p *= 2)
    s << "<text x=\"" << fmt(X(p), 1) << "\" y=\"" << top + H + 14 << "\" font-size=\"10\" text-anchor=\"middle\">" << p
      << "</text>";
  for (int i = 0; i <= 4; ++i)
    s << "<text x=\"" << left - 4 << "\" y=\"" << fmt(Y(vmax * i / 4) + 3, 1)
      << "\" font-size=\"10\" text-anchor=\"end\">" << fmt(vmax * i / 4, metric == "efficiency" ? 2 : 0) << "</text>";
  s << "<text x=\"" << left + W / 2 << "\" y=\"" << top + H + 30
    << "\" font-size=\"11\" text-anchor=\"middle\">workers P (log scale); " << esc(metric) << "</text>";
  int i = 0;
  for (const auto& [name, pts] : series) {
    const char* col = kPalette[i % 10];
    std::ostringstream d;
    for (const auto& [p, v] : pts) d << (d.tellp() == 0 ? "M" : " L") << fmt(X(p), 1) << " " << fmt(Y(v), 1);
    s << "<path class=\"series\" d=\"" << d.str() << "\" fill=\"none\" stroke=\"" << col
      << "\" stroke-width=\"2\"><title>" << esc(name) << "</title></path>";
    s << "<text x=\"" << left + W + 10 << "\" y=\"" << top + 12 + 14 * i << "\" font-size=\"11\" fill=\"" << col
      << "\">" << esc(name.size() > 40 ? name.substr(0, 40) + "..." : name) << "</text>";
    ++i;
  }
  s << "</svg>";
  return s.str();
}

}  // namespace

std::string gantt_svg(const json& run) {
  check_run_record(run, "run");
  return gantt_checked(run);
}

std::string heatmap_svg(const json& run, const std::string& png) {
  check_run_record(run, "run");
  return heatmap_checked(run, png);
}

std::string curves_svg(const std::vector<json>& runs, const std::string& metric) {
  std::vector<const json*> all;
  for (const auto& r : runs) {
    check_run_record(r, "run");
    all.push_back(&r);
  }
  return curves_checked(all, metric);
}

json chrome_trace(const json& run) {
  check_run_record(run, "run");
  json ev = json::array();
  const int workers = static_cast<int>(num(run, "threads", 1));
  // a distributed run (render --distribute, simulate --ranks): a process per rank, a thread per worker in it
  const int per_rank = std::max(1, static_cast<int>(num(run, "threads_per_rank", workers)));
  const bool ranked = run.contains("threads_per_rank");
  auto pid = [&](int w) { return ranked ? w / per_rank : 0; };
  auto tid = [&](int w) { return ranked ? w % per_rank : w; };
  // tracks for the workers that appear (a record may declare a million workers and use few)
  std::set<int> used;
  for (const char* list : {"tasks", "events"})
    if (run.contains(list))
      for (const auto& x : run[list]) used.insert(x.value("worker", 0));
  std::set<int> ranks_named;
  for (int w : used) {
    if (w >= workers) continue;
    if (ranked && ranks_named.insert(pid(w)).second)
      ev.push_back({{"name", "process_name"},
                    {"ph", "M"},
                    {"pid", pid(w)},
                    {"args", {{"name", "rank " + std::to_string(pid(w))}}}});
    ev.push_back({{"name", "thread_name"},
                  {"ph", "M"},
                  {"pid", pid(w)},
                  {"tid", tid(w)},
                  {"args", {{"name", (ranked ? "thread " : "worker ") + std::to_string(tid(w))}}}});
  }
  if (run.contains("tasks"))
    for (const auto& t : run["tasks"]) {
      const auto& r = t["rect"];
      json args = {{"rect", r}};
      if (t.contains("counters")) args["counters"] = t["counters"];
      ev.push_back({{"name", "tile [" + std::to_string(r[0].get<int>()) + "," + std::to_string(r[1].get<int>()) + "," +
                                 std::to_string(r[2].get<int>()) + "," + std::to_string(r[3].get<int>()) + ")"},
                    {"cat", "task"},
                    {"ph", "X"},
                    {"pid", pid(t.value("worker", 0))},
                    {"tid", tid(t.value("worker", 0))},
                    {"ts", 1e6 * num(t, "start_s")},
                    {"dur", 1e6 * (num(t, "end_s") - num(t, "start_s"))},
                    {"args", args}});
    }
  if (run.contains("events"))
    for (const auto& e : run["events"])
      ev.push_back({{"name", e.value("kind", "event")},
                    {"cat", "decision"},
                    {"ph", "i"},
                    {"s", "t"},
                    {"pid", pid(e.value("worker", 0))},
                    {"tid", tid(e.value("worker", 0))},
                    {"ts", 1e6 * num(e, "t_s")},
                    {"args", {{"rect", e.contains("rect") ? e["rect"] : json()}, {"other", e.value("other", -1)}}}});
  return {
      {"traceEvents", ev},
      {"displayTimeUnit", "ms"},
      {"otherData", {{"policy", label(run)}, {"mode", run.value("mode", "real")}, {"scene", run.value("scene", "")}}}};
}

RunSelector parse_run_selector(const std::string& text) {
  RunSelector out;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const auto comma = text.find(',', pos);
    const std::string item = text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == item.size())
      throw UsageError("run selector '" + text + "': '" + item + "' is not key=value (e.g. policy=fifo,P=64)");
    std::string key = item.substr(0, eq);
    if (key == "threads") key = "P";
    if (key != "policy" && key != "P" && key != "mode" && key != "scene" && key != "tiles")
      throw UsageError("run selector '" + text + "': unknown key '" + key + "' (valid: policy, P, mode, scene, tiles)");
    out.emplace_back(key, item.substr(eq + 1));
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return out;
}

bool run_matches(const RunSelector& selector, const json& run) {
  for (const auto& [k, v] : selector) {
    if (k == "policy" && run.value("policy", std::string()) != v && label(run) != v) return false;
    if (k == "P" && std::to_string(static_cast<long long>(num(run, "threads", 1))) != v) return false;
    if (k == "mode" && run.value("mode", std::string("real")) != v) return false;
    if (k == "scene" && run.value("scene", std::string()) != v) return false;
    if (k == "tiles" && run.value("tiles", std::string()) != v) return false;
  }
  return true;
}

bool run_selected(const std::vector<RunSelector>& selection, const json& run) {
  return std::any_of(selection.begin(), selection.end(), [&](const RunSelector& s) { return run_matches(s, run); });
}

std::string html_report(const std::vector<json>& runs, const ReportOptions& o) {
  for (std::size_t i = 0; i < runs.size(); ++i) check_run_record(runs[i], "run " + std::to_string(i));
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html xmlns=\"http://www.w3.org/1999/xhtml\" lang=\"en\"><head><meta "
       "charset=\"utf-8\"/><title>"
    << esc(o.title) << "</title><style>body{font-family:sans-serif;margin:20px;max-width:1300px}"
    << "table{border-collapse:collapse;font-size:12px}td,th{border:1px solid #ccc;padding:3px 6px;text-align:right}"
    << "th{background:#f3f3f3}td.l{text-align:left}h2{margin-top:28px}figure{margin:10px 0}</style></head><body>";
  h << "<h1>" << esc(o.title) << "</h1>";
  // the scene(s) and a reading guide
  h << "<p>" << runs.size() << (runs.size() == 1 ? " run" : " runs")
    << ". makespan/LB is the makespan over the run's own lower bound max(work / P, longest "
       "task), which moves with the policy's splitting and cannot rank policies; makespan/bound is over the common "
       "bound "
       "of the tiling: its whole tiles' work over P, or its costliest row, whichever is larger, the same for every "
       "policy (priced by the cost model for modelled runs, measured on one thread for real ones, where noise can put "
       "a run a little below 1); redundant work is the work done beyond the tiling's whole tiles. "
    << "efficiency is work / (P makespan); redundant points are the points swept beyond the least any run of the same "
       "scene and image swept (the cost of splitting into more shafts). Simulated and emulated runs are priced by the "
       "cost "
       "model (docs/simulator.md gives its measured error).</p>";
  // smallest points per (scene, image) as the single-render reference
  std::map<std::string, double> least;
  auto key = [](const json& r) { return r.value("scene", "") + "|" + (r.contains("image") ? r["image"].dump() : ""); };
  for (const auto& r : runs) {
    const double pts = r.contains("counters") ? num(r["counters"], "points") : 0;
    auto [it, fresh] = least.try_emplace(key(r), pts);
    if (!fresh) it->second = std::min(it->second, pts);
  }
  // the trust of the modelled rows, said before the numbers
  std::size_t modelled = 0, unvalidated = 0, missed = 0, unsynchronised = 0;
  for (const auto& r : runs) {
    if (r.value("mode", "real") == "real") continue;
    ++modelled;
    const json none = json::object();
    const json& m = r.contains("model") && r["model"].is_object() ? r["model"] : none;
    const bool held = m.contains("held_out") && m["held_out"].is_object();
    const bool probed = m.contains("probe_score") && m["probe_score"].is_number();
    if (!held && !probed) ++unvalidated;
    else if ((held && !m["held_out"].value("warning", "").empty()) || (probed && m["probe_score"].get<double>() > 1))
      ++missed;
    if (r.value("mode", "real") == "simulated" && !(m.contains("synchronisation") && m["synchronisation"].is_object()))
      ++unsynchronised;
  }
  if (modelled > 0)
    h << "<p class=\"trust\"><b>Model trust:</b> " << modelled << " runs are priced by a cost model. " << unvalidated
      << " of them come from a profile whose error on work it was not fitted on was not measured (a profile's "
         "held-out probes, or <code>parzsweep profile --validate</code>, measure it), "
      << missed << " from one that missed the goal (median 10%, p90 25%), and " << unsynchronised
      << " simulated ones charge none of the executor's start and wake-up costs (a profile from before they were "
         "measured); the last column gives each run's errors (docs/simulator.md).</p>";
  // records without a key the report places runs by: said, naming the key, not merged silently
  std::string lacking;
  for (const auto& key : report_keys()) {
    const auto lacks = [&](const json& r) { return !r.contains(key); };
    const auto first = std::find_if(runs.begin(), runs.end(), lacks);
    if (first != runs.end())
      lacking += (lacking.empty() ? "" : "; ") + std::to_string(std::count_if(runs.begin(), runs.end(), lacks)) +
                 " lack '" + key + "' (e.g. " + label(*first) + ")";
  }
  if (!lacking.empty())
    h << "<p class=\"warning\"><b>Incomplete records:</b> " << esc(lacking)
      << ". They are drawn, with '?' where the key would go, and grouped with any others that lack it; "
         "analysis::run_record writes every key the report reads.</p>";
  // the answer first: per group of comparable runs, who wins at each P, and the curves of that
  // group alone (runs of different scenes, sizes, tilings or modes are never merged)
  std::map<std::string, std::vector<const json*>> facets;
  for (const auto& r : runs) facets[facet_of(r)].push_back(&r);
  h << "<h2>Which policy wins where</h2><p>" << facets.size() << (facets.size() == 1 ? " group" : " groups")
    << " of comparable runs (scene, image size, tiling, mode).</p>";
  for (const auto& [facet, group] : facets) {
    h << winners_html(facet, group);
    std::set<int> ps;
    for (const json* r : group) ps.insert(static_cast<int>(num(*r, "threads", 1)));
    if (ps.size() > 1)
      h << "<figure>" << curves_checked(group, "speedup") << "</figure><figure>" << curves_checked(group, "efficiency")
        << "</figure>";
    h << "</section>";
  }
  if (const std::string study = study_html(runs); !study.empty())
    h << "<h2>Across tilings: the study's bound</h2>" << study;
  h << "<h2>Per-policy table</h2><table "
       "class=\"runs\"><tr><th>scene</th><th>policy</th><th>mode</th><th>P</th><th>tiles</th>"
    << "<th>makespan ms</th><th>LB ms</th><th>makespan/LB</th><th>common bound ms</th><th>makespan/bound</th><th>bound "
       "binds</th>"
    << "<th>redundant work ms</th><th>efficiency</th><th>max/mean busy</th>"
    << "<th>relative imbalance</th><th>idle per worker ms</th><th>overhead ms</th><th>set-up ms</th><th>wrap-up ms</th>"
    << "<th>splits</th><th>steals</th><th>shares</th><th>points</th><th>redundant "
       "points</th><th>fragments</th><th>runs: min..max ms</th>"
    << "<th>model error: fit; held out (median, p90)</th></tr>";
  for (const auto& r : runs) {
    const double p = std::max(1.0, num(r, "threads", 1));
    const double mk = num(r, "makespan_s"), work = num(r, "work_s");
    const double pts = r.contains("counters") ? num(r["counters"], "points") : 0;
    const double lo = least[key(r)];
    // scheduling overhead: worker time inside the frame not spent in tasks, beyond idling at the end
    double idle = 0;
    if (r.contains("workers"))
      for (const auto& w : r["workers"]) idle += num(w, "idle_s");
    double tail = 0;  // idle after each worker's last task: waiting for the others, not overhead
    if (r.contains("tasks")) {
      std::vector<double> last(static_cast<std::size_t>(p), 0.0);
      for (const auto& t : r["tasks"]) {
        const auto w = static_cast<std::size_t>(t.value("worker", 0));
        if (w < last.size()) last[w] = std::max(last[w], num(t, "end_s"));
      }
      for (double l : last) tail += std::max(0.0, mk - l);
    }
    const double overhead = std::max(0.0, p * mk - work - tail);
    // the policy's own planning before its workers start, host seconds (outside the makespan);
    // run.json files older than setup_host_s have it as prepare_s
    const double setup = num(r, "setup_host_s", num(r, "prepare_s"));
    const double wrapup = num(r, "teardown_host_s");  // and after its workers end (0 in older files)
    std::string range = "-";  // several runs of the case (simulate --runs): this is the median one
    if (r.contains("runs_makespan_s") && r["runs_makespan_s"].is_array() && !r["runs_makespan_s"].empty()) {
      double lo_ms = 1e300, hi_ms = 0;
      for (const auto& v : r["runs_makespan_s"])
        if (v.is_number())
          lo_ms = std::min(lo_ms, 1e3 * v.get<double>()), hi_ms = std::max(hi_ms, 1e3 * v.get<double>());
      if (hi_ms >= lo_ms) range = std::to_string(r["runs_makespan_s"].size()) + ": " + fmt(lo_ms) + ".." + fmt(hi_ms);
    }
    h << "<tr><td class=\"l\">" << esc(r.value("scene", std::string("?"))) << "</td><td class=\"l\">" << esc(label(r))
      << "</td><td class=\"l\">" << esc(r.value("mode", "real")) << "</td><td>" << static_cast<int>(p) << "</td><td>"
      << esc(r.value("tiles", "")) << "</td><td>" << fmt(1e3 * mk) << "</td><td>" << fmt(1e3 * num(r, "lower_bound_s"))
      << "</td><td>" << fmt(num(r, "makespan_over_lb")) << "</td><td>"
      << (r.contains("common_bound_s") ? fmt(1e3 * num(r, "common_bound_s")) : std::string("-")) << "</td><td>"
      << (r.contains("common_bound_s") ? fmt(num(r, "makespan_over_common_bound")) : std::string("-"))
      << "</td><td class=\"l\">" << esc(r.value("bound_binds", "-")) << "</td><td>"
      << (r.contains("redundant_work_s") ? fmt(1e3 * num(r, "redundant_work_s")) : std::string("-")) << "</td><td>"
      << fmt(num(r, "efficiency")) << "</td><td>" << fmt(num(r, "imbalance_max_over_mean")) << "</td><td>"
      << fmt(num(r, "relative_imbalance")) << "</td><td>" << fmt(1e3 * idle / p) << "</td><td>" << fmt(1e3 * overhead)
      << "</td><td>" << fmt(1e3 * setup) << "</td><td>" << fmt(1e3 * wrapup) << "</td><td>" << num(r, "splits")
      << "</td><td>" << num(r, "steals") << "</td><td>" << num(r, "shares") << "</td><td>"
      << static_cast<long long>(pts) << "</td><td>" << (lo > 0 ? fmt(100 * (pts - lo) / lo, 1) + "%" : "-")
      << "</td><td>" << (r.contains("counters") ? static_cast<long long>(num(r["counters"], "fragments")) : 0)
      << "</td><td>" << esc(range) << "</td><td class=\"l\">" << esc(model_text(r)) << "</td></tr>";
  }
  h << "</table>";
  if (!runs.empty()) {
    // the heat map of the run with the most tasks drawn from real measurements, else the first
    const json* hm = &runs.front();
    for (const auto& r : runs)
      if (r.value("mode", "real") == "real") {
        hm = &r;
        break;
      }
    h << "<h2>Tile costs over the image</h2><p>" << esc(label(*hm)) << ", " << esc(hm->value("mode", "real"))
      << ", P = " << num(*hm, "threads", 1) << "</p><figure>" << heatmap_checked(*hm, o.image_png) << "</figure>";
  }
  h << "<h2>Gantt charts</h2>";
  std::vector<const json*> chosen;  // the runs the selectors name, else the first ones
  for (const auto& r : runs)
    if (o.gantt.empty() || run_selected(o.gantt, r)) chosen.push_back(&r);
  if (!o.gantt.empty()) h << "<p>" << chosen.size() << " of " << runs.size() << " runs match the chosen selection.</p>";
  const std::size_t matching = chosen.size();
  if (chosen.size() > o.max_gantt) chosen.resize(o.max_gantt);
  // the charts of one group of comparable runs share a time axis: their longest makespan
  std::map<std::string, double> group_span;
  for (const json* rp : chosen) {
    double& g = group_span[facet_of(*rp)];
    g = std::max(g, num(*rp, "makespan_s"));
  }
  for (const json* rp : chosen) {
    const json& r = *rp;
    const std::string group = facet_of(r);
    h << "<h3>" << esc(label(r)) << " (" << esc(r.value("mode", "real")) << ", P = " << num(r, "threads", 1)
      << ", tiles " << esc(r.value("tiles", "")) << "): makespan " << fmt(1e3 * num(r, "makespan_s"))
      << " ms, makespan/LB " << fmt(num(r, "makespan_over_lb")) << "</h3><p class=\"axis\">time axis 0.."
      << fmt(1e3 * group_span[group]) << " ms, shared by the charts of " << esc(group) << "</p><figure>"
      << gantt_checked(r, group_span[group]) << "</figure>";
  }
  if (matching > o.max_gantt)
    h << "<p>(" << matching - o.max_gantt << " more runs in the table only; --max-gantt draws more)</p>";
  h << "</body></html>\n";
  return h.str();
}

}  // namespace parz::analysis
