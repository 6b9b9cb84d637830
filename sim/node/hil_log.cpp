#include "sim/node/hil_log.hpp"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <sstream>
#include <unordered_map>

namespace wmr::sim::node {

int CsvTable::col(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return static_cast<int>(i);
  }
  return -1;
}

std::string read_csv(const std::string& path, CsvTable& out) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return "cannot open " + path;
  std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (f.bad()) return "cannot read " + path;
  out = CsvTable{};
  if (text.empty()) return path + ": empty";
  if (text.back() != '\n') {
    // The writer did not finish the last line: drop it (and say so), keep everything before it.
    const auto nl = text.rfind('\n');
    out.cut_line = static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')) + 1;
    text.erase(nl == std::string::npos ? 0 : nl + 1);
    if (text.empty()) return path + ": line 1 (the header) was cut";
  }
  std::size_t pos = 0;
  std::size_t n = 0;
  auto next_line = [&](std::string& line) {
    if (pos >= text.size()) return false;
    const auto nl = text.find('\n', pos);
    line.assign(text, pos, nl - pos);
    pos = nl + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    ++n;
    return true;
  };
  std::string line;
  (void)next_line(line);
  {
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) out.header.push_back(cell);
  }
  while (next_line(line)) {
    if (line.empty()) continue;
    std::vector<double> row;
    row.reserve(out.header.size());
    const char* p = line.c_str();
    while (*p != '\0') {
      char* end = nullptr;
      row.push_back(std::strtod(p, &end));
      if (end == p || (*end != ',' && *end != '\0')) return path + ": line " + std::to_string(n) + ": not a number";
      p = end;
      if (*p == ',') ++p;
    }
    if (row.size() != out.header.size()) return path + ": line " + std::to_string(n) + ": wrong column count";
    out.rows.push_back(std::move(row));
  }
  return "";
}

std::string merge_hil_rows(const CsvTable& plant, const CsvTable* fw, std::vector<LogRow>& out) {
  auto need = [](const CsvTable& t, const char* name, int& idx) {
    idx = t.col(name);
    return idx >= 0;
  };
  struct {
    int k, t, x0, y0, phi, v1, v2, y1, y2, yd1, yd2, e1, e2, uc1, uc2, us1, us2;
  } p{};
  if (!need(plant, "k", p.k) || !need(plant, "t_s", p.t) || !need(plant, "x0_m", p.x0) || !need(plant, "y0_m", p.y0) ||
      !need(plant, "phi_rad", p.phi) || !need(plant, "v1_mps", p.v1) || !need(plant, "v2_radps", p.v2) ||
      !need(plant, "y1_true_m", p.y1) || !need(plant, "y2_true_m", p.y2) || !need(plant, "yd1_m", p.yd1) ||
      !need(plant, "yd2_m", p.yd2) || !need(plant, "e1_m", p.e1) || !need(plant, "e2_m", p.e2) ||
      !need(plant, "u_cmd1_V", p.uc1) || !need(plant, "u_cmd2_V", p.uc2) || !need(plant, "u_as1_V", p.us1) ||
      !need(plant, "u_as2_V", p.us2)) {
    return "plant log: missing column";
  }
  struct {
    int k, y1, y2, phi, ua1, ua2, th1, th2, th3, th4, rho, yh1, yh2, yhd1, yhd2, status;
  } w{};
  std::unordered_map<long long, std::size_t> by_k;
  if (fw != nullptr) {
    const CsvTable& t = *fw;
    if (!need(t, "k", w.k) || !need(t, "y1_m", w.y1) || !need(t, "y2_m", w.y2) || !need(t, "phi_meas_rad", w.phi) ||
        !need(t, "u_a1_V", w.ua1) || !need(t, "u_a2_V", w.ua2) || !need(t, "theta_hat1", w.th1) ||
        !need(t, "theta_hat2", w.th2) || !need(t, "theta_hat3", w.th3) || !need(t, "theta_hat4", w.th4) ||
        !need(t, "rho_hat", w.rho) || !need(t, "yhat1_m", w.yh1) || !need(t, "yhat2_m", w.yh2) ||
        !need(t, "yhat_dot1_mps", w.yhd1) || !need(t, "yhat_dot2_mps", w.yhd2) || !need(t, "status", w.status)) {
      return "firmware log: missing column";
    }
    for (std::size_t i = 0; i < t.rows.size(); ++i) by_k[static_cast<long long>(t.rows[i][w.k])] = i;
  }
  out.clear();
  out.reserve(plant.rows.size());
  for (const auto& r : plant.rows) {
    LogRow row;
    row.t_s = r[p.t];
    row.q = Vec3{r[p.x0], r[p.y0], r[p.phi]};
    row.v = Vec2{r[p.v1], r[p.v2]};
    row.y_true_m = Vec2{r[p.y1], r[p.y2]};
    row.yd_m = Vec2{r[p.yd1], r[p.yd2]};
    row.e_m = Vec2{r[p.e1], r[p.e2]};
    row.u_as_V = Vec2{r[p.us1], r[p.us2]};
    row.u_a_V = Vec2{r[p.uc1], r[p.uc2]};
    if (fw != nullptr) {
      const auto it = by_k.find(static_cast<long long>(r[p.k]));
      if (it == by_k.end()) return "firmware log has no row for k = " + std::to_string(static_cast<long long>(r[p.k]));
      const auto& f = fw->rows[it->second];
      row.y_meas_m = Vec2{f[w.y1], f[w.y2]};
      row.phi_meas_rad = f[w.phi];
      row.u_a_V = Vec2{f[w.ua1], f[w.ua2]};
      row.theta_hat = Vec4{f[w.th1], f[w.th2], f[w.th3], f[w.th4]};
      row.rho_hat = f[w.rho];
      row.yhat_m = Vec2{f[w.yh1], f[w.yh2]};
      row.yhat_dot_mps = Vec2{f[w.yhd1], f[w.yhd2]};
      row.status = static_cast<std::uint8_t>(f[w.status]);
    }
    out.push_back(row);
  }
  return "";
}

}  // namespace wmr::sim::node
