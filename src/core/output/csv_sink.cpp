#include <charconv>
#include <cstdio>
#include <limits>
#include <type_traits>
#include <utility>

#include "duav/error.hpp"
#include "duav/output.hpp"
#include "duav/telemetry_fields.inc"

namespace duav {

// The columns are the telemetry field table's (python/duav/columns.csv), in its order; each one's
// TickRecord member has the type the table says.
#define DUAV_CHECK_TYPE(name, type, record, message, field)                                   \
  static_assert(                                                                              \
      std::is_same_v<std::decay_t<decltype(std::declval<const TickRecord&>().record)>, type>, \
      "columns.csv: the type of " #name " is not that of TickRecord::" #record);
DUAV_TELEMETRY_FIELDS(DUAV_CHECK_TYPE)
#undef DUAV_CHECK_TYPE

const std::vector<std::string>& csv_columns() {
#define DUAV_NAME(name, type, record, message, field) #name,
  static const std::vector<std::string> columns = {DUAV_TELEMETRY_FIELDS(DUAV_NAME)};
#undef DUAV_NAME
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
void put(std::string& line, bool v) {
  line += v ? '1' : '0';
}
void put(std::string& line, RunPhase v) {
  line += to_string(v);
}
}  // namespace

void CsvSink::on_tick(const TickRecord& r) {
  // By the tick's own index: the rows are every Nth control tick whichever ticks the loop hands
  // on (telemetry.rate_hz does not thin the CSV).
  if (r.tick % decimation_ != 0) return;
  std::string& line = line_;
  line.clear();
  // Every column followed by a comma; the last comma becomes the row's end.
#define DUAV_PUT(name, type, record, message, field) \
  put(line, r.record);                               \
  line += ',';
  DUAV_TELEMETRY_FIELDS(DUAV_PUT)
#undef DUAV_PUT
  line.back() = '\n';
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
