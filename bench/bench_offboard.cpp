// Round-trip latency of controller.type: external (docs/offboard.md, docs/performance.md): from
// the publish of a controller_input_t to the receipt of its controller_output_t, through the LCM
// link duav_run uses, with each client program started by that link on a private udpm port.
// Clients are measured in interleaved rounds (client A, client B, A, B, ...); the table gives the
// median over rounds of each round's p50, p99 and max. Run it on a bus: bench/bench_offboard.sh.
//
//   bench_offboard [--round-trips N] [--rounds R] LABEL=PROGRAM[,ARG...] ...
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "duav/error.hpp"
#include "duav/lcm_controller_link.hpp"

namespace {

struct Client {
  std::string label;
  std::vector<std::string> argv;
};

struct RoundResult {
  double p50_us, p99_us, max_us;
};

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const std::size_t i = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(i, v.size() - 1)];
}

double median(std::vector<double> v) {
  return percentile(std::move(v), 0.5);
}

/// Waits for the reply to `tick`, resending every 50 ms (a starting client). Returns the
/// round-trip time of the first send answered, in us.
double round_trip(duav::ControllerLink& link, std::int64_t tick, double timeout_s) {
  duav::ControllerRequest req;
  req.tick = tick;
  req.input.t_s = 0.001 * static_cast<double>(tick);
  req.input.dt_s = 0.001;
  req.input.z_mm = static_cast<double>(tick % 100);
  const std::int64_t give_up = link.now_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  for (;;) {
    const std::int64_t sent = link.now_ns();
    link.send(req);
    const std::int64_t resend = sent + 50'000'000;
    for (;;) {
      duav::ControllerReply reply;
      const auto got = link.receive(std::min(resend, give_up), reply);
      if (got == duav::ControllerLink::Received::kReply && reply.tick == tick) {
        return static_cast<double>(link.now_ns() - sent) * 1e-3;
      }
      if (got == duav::ControllerLink::Received::kNothing) break;
    }
    const std::string gone = link.peer_failure();
    if (!gone.empty()) throw duav::Error(gone);
    if (link.now_ns() >= give_up) throw duav::Error("no reply from " + link.describe());
  }
}

RoundResult measure(const Client& c, int round_trips) {
  auto link =
      duav::make_lcm_controller_link(duav::private_controller_url(), "BENCH_CONTROL", c.argv);
  round_trip(*link, -1, 20.0);  // the client is up
  std::vector<double> us;
  us.reserve(static_cast<std::size_t>(round_trips));
  for (int k = 0; k < round_trips; ++k) us.push_back(round_trip(*link, k, 5.0));
  return {percentile(us, 0.5), percentile(us, 0.99), *std::max_element(us.begin(), us.end())};
}

}  // namespace

int main(int argc, char** argv) {
  int round_trips = 5000, rounds = 5;
  std::vector<Client> clients;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--round-trips" && i + 1 < argc) {
      round_trips = std::atoi(argv[++i]);
    } else if (a == "--rounds" && i + 1 < argc) {
      rounds = std::atoi(argv[++i]);
    } else if (a.find('=') != std::string::npos) {
      Client c;
      c.label = a.substr(0, a.find('='));
      std::stringstream rest(a.substr(a.find('=') + 1));
      std::string part;
      while (std::getline(rest, part, ',')) c.argv.push_back(part);
      clients.push_back(c);
    } else {
      std::cerr
          << "usage: bench_offboard [--round-trips N] [--rounds R] LABEL=PROGRAM[,ARG...] ...\n";
      return 2;
    }
  }
  if (clients.empty() || round_trips < 1 || rounds < 1) {
    std::cerr
        << "usage: bench_offboard [--round-trips N] [--rounds R] LABEL=PROGRAM[,ARG...] ...\n";
    return 2;
  }
  std::vector<std::vector<RoundResult>> results(clients.size());
  try {
    for (int r = 0; r < rounds; ++r) {
      for (std::size_t c = 0; c < clients.size(); ++c) {
        results[c].push_back(measure(clients[c], round_trips));
      }
    }
  } catch (const std::exception& e) {
    std::cerr << "bench_offboard: " << e.what() << "\n";
    return 1;
  }
  std::printf(
      "round trip publish -> reply, %d round trips x %d interleaved rounds "
      "(median over rounds)\n",
      round_trips, rounds);
  std::printf("%-10s %10s %10s %10s\n", "client", "p50 [us]", "p99 [us]", "max [us]");
  for (std::size_t c = 0; c < clients.size(); ++c) {
    std::vector<double> p50, p99, mx;
    for (const auto& x : results[c]) {
      p50.push_back(x.p50_us);
      p99.push_back(x.p99_us);
      mx.push_back(x.max_us);
    }
    std::printf("%-10s %10.1f %10.1f %10.1f\n", clients[c].label.c_str(), median(p50), median(p99),
                median(mx));
  }
  return 0;
}
