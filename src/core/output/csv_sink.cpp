#include <charconv>
#include <cstdio>
#include <limits>

#include "duav/error.hpp"
#include "duav/output.hpp"

namespace duav {

const std::vector<std::string>& csv_columns() {
  // Kept as a table by hand: clang-format would put one name per line.
  // clang-format off
  static const std::vector<std::string> columns = {
      "t_s",         "phase",        "z_d_mm",       "zdot_d_mm_s",  "zddot_d_mm_s2",
      "z_cmd_mm",    "zdot_cmd_mm_s", "zddot_cmd_mm_s2",
      "z_mm",        "zdot_mm_s",    "z_meas_mm",    "zdot_est_mm_s", "e_mm", "e_ctrl_mm",
      "tau_u_req_us", "tau_u_us",    "tau_esc_us",   "applied_pwm_us", "saturated",
      "rate_limited", "sigma",       "k",            "delta",        "kp",
      "ki",          "kd",           "integral",     "tau_v_mm_s2",  "mu_k_1",
      "mu_k_2",      "mu_k_3",       "mu_delta_1",   "mu_delta_2",   "mu_delta_3"};
  // clang-format on
  return columns;
}

CsvSink::CsvSink(const std::string& path, int decimation)
    : out_(path), path_(path), decimation_(decimation < 1 ? 1 : decimation) {
  if (!out_) throw Error("cannot create " + path);
  const auto& cols = csv_columns();
  for (std::size_t i = 0; i < cols.size(); ++i) out_ << (i ? "," : "") << cols[i];
  out_ << '\n';
}

namespace {
// The shortest text that parses back to the same double (std::to_chars without a format), so the
// CSV and the LCM log hold the same values: 0.1 is "0.1", not %.17g's "0.10000000000000001".
// Formatting is most of the writer's time; docs/performance.md has its cost per row.
void put(std::string& line, double v) {
  // 32 characters hold any double: the longest shortest form has 24 (-2.2250738585072014e-308).
  char buf[32];
  const auto result = std::to_chars(buf, buf + sizeof buf, v);
  line.append(buf, result.ptr);
}
}  // namespace

void CsvSink::on_tick(const TickRecord& r) {
  // By the tick's own index: the rows are every Nth control tick whichever ticks the loop hands
  // on (telemetry.rate_hz does not thin the CSV).
  if (r.tick % decimation_ != 0) return;
  std::string& line = line_;
  line.clear();
  put(line, r.t_s);
  line += ',';
  line += to_string(r.phase);
  const ReferenceSample& ref = r.ref;
  for (double v :
       {ref.z_mm, ref.zdot_mm_s, ref.zddot_mm_s2, r.tracked.z_mm, r.tracked.zdot_mm_s,
        r.tracked.zddot_mm_s2, r.meas.z_true_mm, r.meas.zdot_true_mm_s, r.meas.z_mm,
        r.zdot_estimate_mm_s, r.error_mm, r.control_error_mm, r.command.tau_u_requested_us,
        r.command.tau_u_applied_us, r.command.pwm_us, r.meas.applied_pwm_us}) {
    line += ',';
    put(line, v);
  }
  line += r.command.saturated ? ",1" : ",0";
  line += r.command.rate_limited ? ",1" : ",0";
  const ControllerTelemetry& g = r.gains;
  for (double v : {g.sigma, g.k, g.delta, g.kp, g.ki, g.kd, g.integral, g.tau_v, g.mu_k[0],
                   g.mu_k[1], g.mu_k[2], g.mu_delta[0], g.mu_delta[1], g.mu_delta[2]}) {
    line += ',';
    put(line, v);
  }
  line += '\n';
  out_ << line;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string quoted = "\"";
  for (char c : s) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

void CsvSink::on_run_end(const RunSummary&) {
  out_.flush();
  if (!out_) throw Error("writing " + path_ + " failed");
}

}  // namespace duav
