// duav_run's help: the overview (--help) and one page per mode (--help MODE, --MODE --help),
// laid out from each mode's own text and options. docs/cli.md is generated from this output
// (scripts/gen_cli_doc.py; the ctest cli.doc fails when it drifts).

#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "mode.hpp"

namespace po = boost::program_options;

namespace duav::cli {

void add_common_options(po::options_description& opts, CommonOptions& common) {
  // clang-format off
  opts.add_options()
    ("help,h", "show the overview; --help MODE, or a mode's option with --help (duav_run "
        "--sweep --help), shows that mode's options and examples")
    ("version", "print the duav version")
    ("config,c", po::value<std::string>(&common.config)->value_name("FILE"),
        "experiment config (YAML, configs/*.yaml)")
    ("output,o", po::value<std::string>(&common.output)->value_name("DIR"),
        "output folder (default out/<run.name>; each mode says its own)")
    ("set,s", po::value<std::vector<std::string>>(&common.sets)->composing()
        ->value_name("KEY=VALUE"),
        "override a config key, e.g. --set controller.smc.k1_per_s=0.2 (repeatable; later "
        "ones win)")
    ("seed", po::value<SeedOption>()->value_name("N"),
        "random seed, a whole number from 0 to 2^63-1 (overrides run.seed)")
    ("duration", po::value<double>()->value_name("S"),
        "stop after S seconds of experiment time (overrides run.duration_s)")
    ("quiet,q", "print nothing but errors and warnings");
  // clang-format on
}

namespace {

constexpr std::size_t kWidth = 80;
constexpr std::size_t kDescriptionColumn = 28;

/// Writes `text` from column `column` on, wrapped at spaces so that no line is longer than
/// kWidth, each further line indented by `indent`. A word is never split: one longer than a line
/// (a long path) gets a line of its own.
void wrap(std::ostream& out, const std::string& text, std::size_t column, std::size_t indent) {
  std::istringstream words(text);
  std::string word;
  bool first = true;
  while (words >> word) {
    if (!first && column + 1 + word.size() > kWidth) {
      out << '\n' << std::string(indent, ' ');
      column = indent;
      first = true;
    }
    if (!first) {
      out << ' ';
      ++column;
    }
    out << word;
    column += word.size();
    first = false;
  }
  out << '\n';
}

/// "  -o, --output DIR", "      --realtime[=FACTOR]", "      --compare FILE...".
std::string option_head(const po::option_description& o) {
  std::string head = "  ";
  const std::string short_name =
      o.canonical_display_name(po::command_line_style::allow_dash_for_short);
  if (short_name.size() == 2 && short_name[0] == '-' && short_name[1] != '-') {
    head += short_name + ", ";
  } else {
    head += "    ";
  }
  head += "--" + o.long_name();
  const po::value_semantic& s = *o.semantic();
  if (s.max_tokens() > 0) {
    if (s.min_tokens() == 0) {
      head += "[=" + s.name() + "]";
    } else {
      head += " " + s.name() + (s.max_tokens() > 1 ? "..." : "");
    }
  }
  return head;
}

void print_options(std::ostream& out, const std::string& title,
                   const po::options_description& opts) {
  out << title << ":\n";
  for (const auto& o : opts.options()) {
    const std::string head = option_head(*o);
    out << head;
    std::size_t column = head.size();
    if (column + 2 > kDescriptionColumn) {
      out << '\n';
      column = 0;
    }
    out << std::string(kDescriptionColumn - column, ' ');
    wrap(out, o->description(), kDescriptionColumn, kDescriptionColumn);
  }
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

void print_usage(std::ostream& out, const Mode& mode) {
  for (const auto& line : lines(mode.usage)) {
    out << "  duav_run ";
    wrap(out, line, 11, 15);
  }
}

void print_common(std::ostream& out) {
  CommonOptions unused;
  po::options_description common;
  add_common_options(common, unused);
  print_options(out, "Options of every mode", common);
}

void print_exit_codes(std::ostream& out) {
  out << "Exit codes:\n";
  const char* const codes[][2] = {
      {"0", "success"},
      {"1",
       "the run failed: a limit or the link ended it (it landed first), a solver or serial "
       "error, a figure that could not be drawn"},
      {"2",
       "bad input: a config, sweep or experiment file, or the command line; the message "
       "names the file, the key and the line, and nothing is written"},
      {"130",
       "stopped by SIGINT (Ctrl-C) after landing and writing the outputs; 128+N for "
       "signal N: 143 for SIGTERM"},
  };
  for (const auto& code : codes) {
    const std::string head = std::string("  ") + code[0];
    out << head << std::string(8 - head.size(), ' ');
    wrap(out, code[1], 8, 8);
  }
}

}  // namespace

void print_mode_help(std::ostream& out, const Mode& mode) {
  wrap(out,
       std::string("duav_run") + (mode.trigger[0] ? std::string(" --") + mode.trigger : "") + " (" +
           mode.name + "): " + mode.brief,
       0, 0);
  out << "\nUsage:\n";
  print_usage(out, mode);
  for (const auto& paragraph : lines(mode.description)) {
    if (paragraph.empty()) continue;
    out << '\n';
    wrap(out, paragraph, 0, 0);
  }
  for (const Mode* m : {&mode, mode.also[0], mode.also[1]}) {
    if (!m) continue;
    po::options_description own;
    m->add_options(own);
    out << '\n';
    print_options(out, m->options_title, own);
  }
  out << '\n';
  print_common(out);
  out << "\nExamples:\n";
  const auto example_lines = lines(mode.examples);
  for (std::size_t i = 0; i + 1 < example_lines.size(); i += 2) {
    out << "  duav_run " << example_lines[i] << "\n      ";
    wrap(out, example_lines[i + 1], 6, 6);
  }
  out << '\n';
  print_exit_codes(out);
}

void print_overview(std::ostream& out) {
  wrap(out,
       "duav_run: altitude-control experiments for a ducted-fan UAV, in simulation and on the "
       "rig (Tran, Park, Lee and Kim 2021: PID, SMC, F-SMFC)",
       0, 0);
  out << "\nUsage:\n";
  for (const Mode* const* m = kModes; *m; ++m) print_usage(out, **m);
  out << '\n';
  wrap(out,
       "Modes (duav_run --help MODE, or the mode's option with --help, e.g. duav_run --sweep "
       "--help):",
       0, 0);
  for (const Mode* const* m = kModes; *m; ++m) {
    const std::string head = std::string("  ") + (*m)->name;
    out << head << std::string(14 - head.size(), ' ');
    wrap(out, (*m)->brief, 14, 14);
  }
  out << '\n';
  print_common(out);
  out << '\n';
  print_exit_codes(out);
  out << "\nSee docs/cli.md (every mode's help) and README.md.\n";
}

}  // namespace duav::cli
