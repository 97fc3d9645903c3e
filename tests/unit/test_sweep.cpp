// Sweeps: the file, its expansion, the thread pool, statistics against hand-computed values,
// determinism across thread counts, and the job/summary round trip behind --emit-jobs.

#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/output.hpp"
#include "duav/sha256.hpp"
#include "duav/sweep.hpp"
// The pool is internal to duav_core (not in include/duav/); its behaviour is tested here.
#include "../../src/core/analysis/thread_pool.hpp"

namespace duav {
namespace {

namespace fs = std::filesystem;
const std::string kConfigs = std::string(DUAV_SOURCE_DIR) + "/configs";

SweepSpec spec_from(const std::string& yaml) {
  return parse_sweep(yaml, "test_sweep.yaml", kConfigs);
}

// ---- statistics ------------------------------------------------------------------------------

TEST(SweepStatistics, PercentilesInterpolateBetweenClosestRanks) {
  // 1..10: position q/100 * 9, e.g. p5 at 0.45 -> 1 + 0.45 = 1.45 (numpy's default).
  std::vector<double> v{7, 1, 10, 3, 5, 2, 9, 4, 8, 6};
  const Statistics s = describe(v);
  EXPECT_EQ(s.n, 10u);
  EXPECT_DOUBLE_EQ(s.mean, 5.5);
  // Sum of squared deviations 82.5 over n - 1 = 9.
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(82.5 / 9.0));
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.p5, 1.45);
  EXPECT_DOUBLE_EQ(s.p25, 3.25);
  EXPECT_DOUBLE_EQ(s.median, 5.5);
  EXPECT_DOUBLE_EQ(s.p75, 7.75);
  EXPECT_DOUBLE_EQ(s.p95, 9.55);
  EXPECT_DOUBLE_EQ(s.max, 10.0);
}

TEST(SweepStatistics, SingleValueAndErrors) {
  const Statistics s = describe({4.25});
  EXPECT_EQ(s.n, 1u);
  EXPECT_DOUBLE_EQ(s.mean, 4.25);
  EXPECT_DOUBLE_EQ(s.std, 0.0);
  EXPECT_DOUBLE_EQ(s.p5, 4.25);
  EXPECT_DOUBLE_EQ(s.p95, 4.25);
  EXPECT_THROW(describe({}), InvalidArgument);
  EXPECT_THROW(describe({1.0, std::nan("")}), InvalidArgument);
  EXPECT_THROW(percentile({1.0}, 101.0), InvalidArgument);
}

TEST(SweepStatistics, StdIsStableForLargeOffsets) {
  // A naive sum-of-squares formula loses every digit here; two passes keep them.
  std::vector<double> v;
  for (int i = 0; i < 1000; ++i) v.push_back(1e9 + (i % 2 ? 1.0 : -1.0));
  EXPECT_NEAR(describe(v).std, std::sqrt(1000.0 / 999.0), 1e-9);
}

// ---- the file --------------------------------------------------------------------------------

TEST(SweepFile, GridExpandsLastParameterFastestThenSeeds) {
  const SweepPlan plan = expand_sweep(spec_from(R"(
name: grid
configs: [sim_pid.yaml, sim_smc.yaml]
seeds: [3, 4]
parameters:
  - {key: plant.c_mm_s2, values: [-0.5, -0.4]}
  - {key: noise.std_mm, linspace: [0, 1, 3]}
)"));
  ASSERT_EQ(plan.arms.size(), 2u);
  EXPECT_EQ(plan.arms[0].controller, "pid");
  EXPECT_EQ(plan.arms[1].controller, "smc");
  ASSERT_EQ(plan.points.size(), 6u);
  EXPECT_EQ(plan.points[0].values, (std::vector<double>{-0.5, 0.0}));
  EXPECT_EQ(plan.points[1].values, (std::vector<double>{-0.5, 0.5}));
  EXPECT_EQ(plan.points[2].values, (std::vector<double>{-0.5, 1.0}));
  EXPECT_EQ(plan.points[3].values, (std::vector<double>{-0.4, 0.0}));
  ASSERT_EQ(plan.runs.size(), 2u * 6u * 2u);
  EXPECT_EQ(plan.runs[0].seed, 3u);
  EXPECT_EQ(plan.runs[1].seed, 4u);
  EXPECT_EQ(plan.runs[1].point, 0u);
  EXPECT_EQ(plan.runs[2].point, 1u);
  EXPECT_EQ(plan.runs[12].arm, 1u);
  for (std::size_t i = 0; i < plan.runs.size(); ++i) EXPECT_EQ(plan.runs[i].index, i);
  // A run's config carries its values and seed.
  const SweepRun& r = plan.runs[5];
  const ExperimentConfig cfg = parse_config(plan.arms[0].config_text, "x", r.overrides);
  EXPECT_EQ(cfg.plant.c_mm_s2, -0.5);
  EXPECT_EQ(cfg.noise.std_mm, 1.0);
  EXPECT_EQ(cfg.run.seed, 4u);
  EXPECT_EQ(cfg.run.realtime_factor, 0.0);
}

// --max-runs: shares as even as they go, spread over each arm's runs, renumbered as jobs.
TEST(SweepSample, CoversEveryArmAndSpreadsEachShare) {
  const SweepPlan plan = expand_sweep(spec_from(R"(
name: sample
configs: [sim_pid.yaml, sim_smc.yaml, sim_fsmfc.yaml]
mode: random
samples: 10
parameters:
  - {key: plant.b_mm_s2_per_us, uniform: [0.8, 1.2], relative: true}
)"));
  ASSERT_EQ(plan.runs.size(), 30u);
  // 7 = 3 + 2 + 2; of 10 runs per arm, floor(j * 10 / 3) = 0, 3, 6 and floor(j * 10 / 2) = 0, 5.
  const SweepPlan seven = sample_sweep(plan, 7);
  ASSERT_EQ(seven.runs.size(), 7u);
  const std::vector<std::pair<std::size_t, std::size_t>> expected = {{0, 0}, {0, 3}, {0, 6}, {1, 0},
                                                                     {1, 5}, {2, 0}, {2, 5}};
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(seven.runs[i].index, i);
    EXPECT_EQ(seven.runs[i].arm, expected[i].first);
    EXPECT_EQ(seven.runs[i].point, expected[i].second);
    // Random draw i runs with seed i + 1: the run is the plan's own, unchanged but for its index.
    const SweepRun& original = plan.runs[expected[i].first * 10 + expected[i].second];
    EXPECT_EQ(seven.runs[i].seed, original.seed);
    EXPECT_EQ(seven.runs[i].overrides, original.overrides);
  }
  EXPECT_EQ(seven.sample,
            "7 of the 30 runs: per arm (sim_pid 3, sim_smc 2, sim_fsmfc 2), spread evenly over "
            "each arm's runs (run floor(j m / q) of m, j < q) (points, then seeds, in plan order)");
  // The job a sample's run i becomes carries that run.
  EXPECT_NE(job_command(seven, 4, "duav_run", "/tmp/j", std::nullopt).find("job-000004"),
            std::string::npos);

  const SweepPlan six = sample_sweep(plan, 6);
  EXPECT_EQ(six.sample,
            "6 of the 30 runs: 2 of each of the 3 arms (sim_pid, sim_smc, sim_fsmfc), runs 0, 5 "
            "of each arm's 10 (points, then seeds, in plan order)");
  // 12 = 4 per arm does not divide 10: runs 0, 2, 5, 7 of each arm.
  EXPECT_NE(sample_sweep(plan, 12).sample.find("spread evenly"), std::string::npos);
  EXPECT_EQ(sample_sweep(plan, 12).runs[2].point, 5u);
  EXPECT_NE(sample_sweep(plan, 15).sample.find("runs 0, 2, ..., 8 of each arm's 10"),
            std::string::npos);
  EXPECT_EQ(sample_sweep(plan, 3).runs.size(), 3u);
  EXPECT_NE(sample_sweep(plan, 3).sample.find("run 0 of each arm's 10"), std::string::npos);
  EXPECT_THROW(sample_sweep(plan, 2), InvalidArgument);
  // As many runs as the plan has, or more: the plan itself.
  EXPECT_EQ(sample_sweep(plan, 30).runs.size(), 30u);
  EXPECT_TRUE(sample_sweep(plan, 31).sample.empty());
}

TEST(SweepSample, AGridSampleReachesEveryPoint) {
  // 2 arms x 6 points x 2 seeds: 6 runs of each arm's 12, every 2nd, are the 6 points at seed 3.
  const SweepPlan plan = expand_sweep(spec_from(R"(
name: grid
configs: [sim_pid.yaml, sim_smc.yaml]
seeds: [3, 4]
parameters:
  - {key: plant.c_mm_s2, values: [-0.5, -0.4]}
  - {key: noise.std_mm, linspace: [0, 1, 3]}
)"));
  const SweepPlan sample = sample_sweep(plan, 12);
  ASSERT_EQ(sample.runs.size(), 12u);
  for (std::size_t i = 0; i < 12; ++i) {
    EXPECT_EQ(sample.runs[i].arm, i / 6);
    EXPECT_EQ(sample.runs[i].point, i % 6);
    EXPECT_EQ(sample.runs[i].seed, 3u);
  }
  // Statistics: per arm 6 runs, per point one.
  std::vector<SweepResult> results;
  for (const SweepRun& r : sample.runs) {
    SweepResult res;
    res.index = r.index;
    res.completed = true;
    res.outcome = "completed";
    results.push_back(res);
  }
  for (const GroupStatistics& g : sweep_statistics(sample, results)) {
    EXPECT_EQ(g.runs, g.point ? 1u : 6u) << g.group;
  }
}

TEST(SweepFile, NominalModelKeepsTheControllerOnTheUnperturbedPlant) {
  const char* text = R"(
configs: [sim_smc.yaml]
controller_model: %s
parameters:
  - {key: plant.b_mm_s2_per_us, values: [0.03]}
  - {key: plant.friction_force_N, values: [0.002]}
)";
  char buf[512];
  std::snprintf(buf, sizeof buf, text, "nominal");
  SweepPlan plan = expand_sweep(spec_from(buf));
  ExperimentConfig cfg = parse_config(plan.arms[0].config_text, "x", plan.runs[0].overrides);
  EXPECT_EQ(cfg.plant.b_mm_s2_per_us, 0.03);
  EXPECT_EQ(cfg.controller.smc.model.b_mm_s2_per_us, 0.024674);
  EXPECT_EQ(cfg.controller.smc.model.c_mm_s2, -0.442705);
  // Nominal friction fbar_b / m of sim_smc.yaml: 0.0005 N / 2.39 kg in mm/s^2.
  EXPECT_DOUBLE_EQ(cfg.controller.smc.model.friction_accel_mm_s2, 1000.0 * 0.0005 / 2.39);

  std::snprintf(buf, sizeof buf, text, "follows_plant");
  plan = expand_sweep(spec_from(buf));
  cfg = parse_config(plan.arms[0].config_text, "x", plan.runs[0].overrides);
  EXPECT_EQ(cfg.controller.smc.model.b_mm_s2_per_us, 0.03);
  EXPECT_DOUBLE_EQ(cfg.controller.smc.model.friction_accel_mm_s2, 1000.0 * 0.002 / 2.39);
}

TEST(SweepFile, RandomDrawsAreReproducibleAndHaveTheirDistributions) {
  const std::string text = R"(
configs: [sim_pid.yaml]
mode: random
samples: 4000
random_seed: 11
parameters:
  - {key: plant.b_mm_s2_per_us, uniform: [0.8, 1.2], relative: true}
  - {key: noise.std_mm, log_uniform: [0.01, 1.0]}
  - {key: run.sample_time_s, choice: [0.001, 0.01]}
  - {key: plant.c_mm_s2, normal: [-0.44, 0.02]}
)";
  const auto a = sweep_points(spec_from(text));
  const auto b = sweep_points(spec_from(text));
  ASSERT_EQ(a.size(), 4000u);
  std::vector<double> factor, log_noise, c;
  std::size_t fine = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].values, b[i].values);  // same file, same draws
    ASSERT_GE(a[i].values[0], 0.8);
    ASSERT_LT(a[i].values[0], 1.2);
    ASSERT_GE(a[i].values[1], 0.01);
    ASSERT_LE(a[i].values[1], 1.0);
    ASSERT_TRUE(a[i].values[2] == 0.001 || a[i].values[2] == 0.01);
    factor.push_back(a[i].values[0]);
    log_noise.push_back(std::log10(a[i].values[1]));
    fine += a[i].values[2] == 0.001;
    c.push_back(a[i].values[3]);
  }
  const double n = 4000.0;
  // U(0.8, 1.2): mean 1, std 0.4/sqrt(12). log10 of the log-uniform draw is U(-2, 0). Bounds at
  // four standard errors.
  const Statistics sf = describe(factor);
  EXPECT_NEAR(sf.mean, 1.0, 4 * 0.4 / std::sqrt(12.0) / std::sqrt(n));
  EXPECT_NEAR(sf.std, 0.4 / std::sqrt(12.0), 0.01);
  EXPECT_NEAR(sf.median, 1.0, 0.02);
  EXPECT_NEAR(describe(log_noise).mean, -1.0, 4 * 2.0 / std::sqrt(12.0) / std::sqrt(n));
  EXPECT_NEAR(static_cast<double>(fine) / n, 0.5, 4 * 0.5 / std::sqrt(n));
  const Statistics sc = describe(c);
  EXPECT_NEAR(sc.mean, -0.44, 4 * 0.02 / std::sqrt(n));
  EXPECT_NEAR(sc.std, 0.02, 4 * 0.02 / std::sqrt(2 * n));
  // The 95th percentile of a normal lies 1.645 std above its mean.
  EXPECT_NEAR(sc.p95, -0.44 + 1.645 * 0.02, 0.003);
  // Another random_seed, other draws.
  std::string other = text;
  other.replace(other.find("random_seed: 11"), 15, "random_seed: 12");
  EXPECT_NE(sweep_points(spec_from(other))[0].values, a[0].values);
}

TEST(SweepFile, RandomPointsAreSharedAcrossArmsAndScaledPerArm) {
  const SweepPlan plan = expand_sweep(spec_from(R"(
configs: [sim_pid.yaml, sim_fsmfc.yaml]
mode: random
samples: 5
random_seed: 3
parameters:
  - {key: plant.b_mm_s2_per_us, uniform: [0.8, 1.2], relative: true}
)"));
  ASSERT_EQ(plan.runs.size(), 10u);
  for (std::size_t i = 0; i < 5; ++i) {
    const SweepRun& pid = plan.runs[i];
    const SweepRun& fsmfc = plan.runs[5 + i];
    EXPECT_EQ(pid.point, i);
    EXPECT_EQ(pid.seed, i + 1);  // draw i runs with seed i (seeds default to 1..samples)
    // Both controllers fly the same perturbed plant (common random numbers).
    EXPECT_EQ(pid.values, fsmfc.values);
    EXPECT_DOUBLE_EQ(pid.values[0], plan.points[i].values[0] * 0.024674);
  }
}

void expect_config_error(const std::string& yaml, const std::string& key,
                         const std::string& fragment) {
  try {
    expand_sweep(spec_from(yaml));
    ADD_FAILURE() << "no error for:\n" << yaml;
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), key) << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(SweepFile, BadInputNamesTheKey) {
  expect_config_error("parameters: []\n", "configs", "needs a list");
  expect_config_error("configs: [sim_pid.yaml]\nbogus: 1\n", "bogus", "unknown key");
  expect_config_error(
      "configs: [sim_pid.yaml]\nparameters:\n  - {key: plant.c_mm_s2, uniform: [0, 1]}\n",
      "parameters[0].uniform", "not allowed here");
  expect_config_error("configs: [sim_pid.yaml]\nmode: random\nparameters: []\n", "samples",
                      "needs samples");
  expect_config_error("configs: [sim_pid.yaml]\nmode: random\nsamples: 3\nseeds: [1, 2]\n", "seeds",
                      "give 3 seeds");
  expect_config_error(
      "configs: [sim_pid.yaml]\nparameters:\n  - {key: plant.c_mm_s2, values: [1]}\n"
      "  - {key: plant.c_mm_s2, values: [2]}\n",
      "parameters[1].key", "swept twice");
  expect_config_error("configs: [no_such_file.yaml]\n", "", "cannot read");
  // An invalid point is reported before anything runs, with the point's values.
  expect_config_error(
      "configs: [sim_pid.yaml]\nparameters:\n  - {key: plant.b_mm_s2_per_us, values: [0.02, -1]}\n",
      "parameters", "plant.b_mm_s2_per_us = -1");
  expect_config_error(
      "configs: [sim_pid.yaml]\nparameters:\n  - {key: plant.nonsense, values: [1]}\n",
      "parameters", "unknown key");
  expect_config_error(
      "configs: [sim_pid.yaml]\nparameters:\n  - {key: output.dir, values: [2], relative: true}\n",
      "parameters", "no numeric value");
}

// ---- the pool and the runs -------------------------------------------------------------------

TEST(ThreadPool, RunsEveryTaskOnSeveralThreadsAndRethrows) {
  detail::ThreadPool pool(2);
  std::mutex m;
  std::set<std::thread::id> ids;
  std::atomic<int> count{0};
  for (int i = 0; i < 64; ++i) {
    pool.submit([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      std::lock_guard<std::mutex> lock(m);
      ids.insert(std::this_thread::get_id());
      ++count;
    });
  }
  pool.wait();
  EXPECT_EQ(count.load(), 64);
  EXPECT_EQ(ids.size(), 2u);
  pool.submit([] { throw Error("boom"); });
  pool.submit([&] { ++count; });
  EXPECT_THROW(pool.wait(), Error);
  EXPECT_EQ(count.load(), 65);
}

// Small but real: three controllers, two plants, two noise seeds, 20 s at 10 ms (RK4, the
// integrator for sweeps).
const char* kSmallSweep = R"(
name: small
configs: [sim_pid.yaml, sim_smc.yaml, sim_fsmfc.yaml]
set: [run.sample_time_s=0.01, integrator.method=rk4, noise.std_mm=0.5, run.duration_s=20,
      reference.end_s=20, "reference.type=hold", reference.z_mm=100]
seeds: [1, 2]
parameters:
  - {key: plant.c_mm_s2, values: [-0.442705, -0.35]}
)";

TEST(SweepRun, IdenticalResultsWithOneAndTwoThreads) {
  const SweepPlan plan = expand_sweep(spec_from(kSmallSweep));
  ASSERT_EQ(plan.runs.size(), 12u);
  SweepOptions one;
  one.threads = 1;
  SweepOptions two;
  two.threads = 2;
  std::size_t last_done = 0;
  two.progress = [&](std::size_t done, std::size_t total, const SweepResult&) {
    EXPECT_EQ(done, last_done + 1);  // serialised, counted once each
    EXPECT_EQ(total, 12u);
    last_done = done;
  };
  const auto r1 = run_sweep(plan, one);
  const auto r2 = run_sweep(plan, two);
  ASSERT_EQ(r1.size(), 12u);
  ASSERT_EQ(r2.size(), 12u);
  EXPECT_EQ(last_done, 12u);
  for (std::size_t i = 0; i < r1.size(); ++i) {
    EXPECT_EQ(r1[i].index, i);
    EXPECT_EQ(r2[i].index, i);
    EXPECT_TRUE(r1[i].completed) << r1[i].outcome;
    EXPECT_EQ(r1[i].outcome, r2[i].outcome);
    EXPECT_EQ(r1[i].ticks, r2[i].ticks);
    EXPECT_EQ(r1[i].ticks, 2000);
    for (const MetricField& f : sweep_metric_fields()) {
      EXPECT_EQ(r1[i].metrics.*(f.member), r2[i].metrics.*(f.member)) << f.name << " run " << i;
    }
  }
  // The runs do differ: seeds change the noise, c changes the plant. Identical results across
  // thread counts therefore mean determinism, not a sweep that ignores its inputs.
  EXPECT_NE(r1[0].metrics.rmse_mm, r1[1].metrics.rmse_mm);
  EXPECT_NE(r1[0].metrics.rmse_mm, r1[2].metrics.rmse_mm);
  // The same job alone gives the same numbers as inside the sweep.
  const SweepResult alone = run_sweep_job(plan, 7, std::nullopt);
  EXPECT_EQ(alone.metrics.rmse_mm, r2[7].metrics.rmse_mm);
}

TEST(SweepRun, StatisticsGroupPerArmAndPoint) {
  const SweepPlan plan = expand_sweep(spec_from(kSmallSweep));
  SweepOptions opts;
  opts.threads = 2;
  const auto results = run_sweep(plan, opts);
  const auto groups = sweep_statistics(plan, results);
  // Three arms, each with two points: 3 * (1 + 2) groups.
  ASSERT_EQ(groups.size(), 9u);
  EXPECT_EQ(groups[0].group, "sim_pid");
  EXPECT_EQ(groups[0].runs, 4u);
  EXPECT_EQ(groups[1].group, "sim_pid/point-0");
  EXPECT_EQ(groups[1].runs, 2u);
  const auto& fields = sweep_metric_fields();
  const std::size_t rmse = 1;
  ASSERT_STREQ(fields[rmse].name, "rmse_mm");
  // Mean of the arm group by hand from its four runs.
  double sum = 0.0;
  for (std::size_t i = 0; i < 4; ++i) sum += results[i].metrics.rmse_mm;
  EXPECT_DOUBLE_EQ(groups[0].metrics[rmse].mean, sum / 4.0);
  EXPECT_DOUBLE_EQ(groups[1].metrics[rmse].median,
                   0.5 * (results[0].metrics.rmse_mm + results[1].metrics.rmse_mm));
}

TEST(SweepRun, StopRequestedBeforeStartRunsNothing) {
  const SweepPlan plan = expand_sweep(spec_from(kSmallSweep));
  std::atomic<bool> stop{true};
  SweepOptions opts;
  opts.threads = 2;
  opts.stop = &stop;
  EXPECT_TRUE(run_sweep(plan, opts).empty());
}

// ---- emitted jobs ----------------------------------------------------------------------------

TEST(SweepJobs, CommandCarriesEveryOverrideQuoted) {
  const SweepPlan plan = expand_sweep(spec_from(kSmallSweep));
  const std::string cmd = job_command(plan, 3, "/opt/duav run", "/tmp/j", 2.5);
  EXPECT_EQ(cmd.rfind("'/opt/duav run' --config ", 0), 0u) << cmd;
  EXPECT_NE(cmd.find("--set run.seed=2"), std::string::npos) << cmd;
  EXPECT_NE(cmd.find("--set plant.c_mm_s2=-0.34999999999999998"), std::string::npos) << cmd;
  EXPECT_NE(cmd.find("--set controller.model.b_mm_s2_per_us=0.024674"), std::string::npos) << cmd;
  EXPECT_NE(cmd.find("--duration 2.5"), std::string::npos) << cmd;
  EXPECT_NE(cmd.find("--output /tmp/j/job-000003 --quiet"), std::string::npos) << cmd;
  EXPECT_EQ(format_override("k", 0.1), "k=0.10000000000000001");
  EXPECT_EQ(std::stod(format_override("k", 0.1).substr(2)), 0.1);
}

TEST(SweepJobs, SummaryRoundTripsToItsJobAndIsRefusedForAnother) {
  // summary.json as the emitted job writes it (the same run as duav_run's:
  // RunBuilder.ASweepPointIsTheDuavRunOfItsConfigBitForBit) reads back to the in-memory result.
  const SweepPlan plan = expand_sweep(spec_from(kSmallSweep));
  const std::size_t index = 9;  // fsmfc, c = -0.442705, seed 2
  std::string summary;
  const SweepResult in_memory = run_sweep_job(plan, index, std::nullopt, nullptr, &summary);
  const SweepResult from_file = result_from_summary(plan, index, summary, "summary.json");
  EXPECT_EQ(from_file.controller, "fsmfc");
  EXPECT_EQ(from_file.outcome, in_memory.outcome);
  EXPECT_EQ(from_file.ticks, in_memory.ticks);
  EXPECT_EQ(from_file.metrics.samples, in_memory.metrics.samples);
  for (const MetricField& f : sweep_metric_fields()) {
    EXPECT_EQ(from_file.metrics.*(f.member), in_memory.metrics.*(f.member)) << f.name;
  }
  // The same summary is not job 8 (another seed) nor job 11 (another c).
  EXPECT_THROW(result_from_summary(plan, 8, summary, "summary.json"), Error);
  try {
    result_from_summary(plan, 11, summary, "summary.json");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("plant.c_mm_s2"), std::string::npos) << e.what();
  }
}

TEST(SweepJobs, MergeListsMissingJobs) {
  const SweepPlan plan = expand_sweep(spec_from(kSmallSweep));
  try {
    merge_job_summaries(plan, {"/nonexistent-duav-dir"});
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("12 of 12 jobs have no summary.json (job-000000"),
              std::string::npos)
        << e.what();
  }
}

TEST(SweepJobs, ChunkSummariesMergeToTheInProcessResultsAndSkipOnRerun) {
  const SweepPlan plan = expand_sweep(spec_from(kSmallSweep));
  const fs::path dir =
      fs::temp_directory_path() / ("duav_test_sweep_chunk_" + std::to_string(::getpid()));
  SweepOptions opts;
  opts.threads = 2;
  opts.summaries_dir = dir.string();
  opts.jobs = {1, 4, 5};
  const auto part = run_sweep(plan, opts);
  ASSERT_EQ(part.size(), 3u);
  EXPECT_EQ(part[1].index, 4u);
  const JobSummaries found = collect_job_summaries(plan, {dir.string()});
  EXPECT_EQ(found.results.size(), 3u);
  EXPECT_EQ(found.missing.size(), 9u);
  EXPECT_TRUE(found.invalid.empty());
  EXPECT_FALSE(found.complete());
  opts.jobs.clear();
  const auto all = run_sweep(plan, opts);  // every job, rewriting 1, 4 and 5 identically
  const auto merged = merge_job_summaries(plan, {dir.string()});
  ASSERT_EQ(merged.size(), all.size());
  for (std::size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(merged[i].index, i);
    EXPECT_EQ(merged[i].outcome, all[i].outcome);
    EXPECT_EQ(merged[i].ticks, all[i].ticks);
    for (const MetricField& f : sweep_metric_fields()) {
      EXPECT_EQ(merged[i].metrics.*(f.member), all[i].metrics.*(f.member)) << f.name;
    }
  }
  EXPECT_THROW(run_sweep(plan,
                         [&] {
                           SweepOptions bad;
                           bad.jobs = {3, 2};
                           return bad;
                         }()),
               Error);
  fs::remove_all(dir);
}

TEST(SweepJobs, SummaryOfAnotherPlanIsRefusedEvenWhereSeedAndValuesAgree) {
  const SweepPlan plan = expand_sweep(spec_from(kSmallSweep));
  std::string other_noise = kSmallSweep;
  other_noise.replace(other_noise.find("noise.std_mm=0.5"), 16, "noise.std_mm=0.7");
  const SweepPlan other = expand_sweep(spec_from(other_noise));
  std::string summary;
  run_sweep_job(other, 2, 1.0, nullptr, &summary);
  try {
    result_from_summary(plan, 2, summary, "s.json");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("std_mm: 0.7"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("another plan"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(result_from_summary(other, 2, summary, "s.json"));
  EXPECT_NE(plan_sha256(plan, std::nullopt), plan_sha256(other, std::nullopt));
  EXPECT_NE(plan_sha256(plan, std::nullopt), plan_sha256(plan, 5.0));
  EXPECT_EQ(plan_sha256(plan, std::nullopt),
            plan_sha256(expand_sweep(spec_from(kSmallSweep)), std::nullopt));
  // A run cut short by a signal is not a result.
  std::atomic<bool> stop{true};
  run_sweep_job(plan, 2, 1.0, &stop, &summary);
  try {
    result_from_summary(plan, 2, summary, "s.json");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("interrupted"), std::string::npos) << e.what();
  }
}

TEST(Sha256, Fips180TestVectors) {
  // FIPS 180-4 examples (one and two blocks) and the empty string.
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  // A million 'a' (many blocks).
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(SweepOutputs, FilesHoldOneRowPerRunAndParseBack) {
  const SweepPlan plan = expand_sweep(spec_from(kSmallSweep));
  SweepOptions opts;
  opts.threads = 2;
  const auto results = run_sweep(plan, opts);
  const fs::path dir =
      fs::temp_directory_path() / ("duav_test_sweep_out_" + std::to_string(::getpid()));
  write_sweep_outputs(dir.string(), plan, results);
  std::ifstream csv(dir / "runs.csv");
  std::string header, line;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("index,job,arm,controller,seed,point,plant.c_mm_s2,outcome,completed,", 0),
            0u)
      << header;
  std::size_t rows = 0;
  while (std::getline(csv, line)) ++rows;
  EXPECT_EQ(rows, 12u);
  const YAML::Node stats = YAML::LoadFile((dir / "stats.json").string());
  ASSERT_EQ(stats["groups"].size(), 9u);
  EXPECT_DOUBLE_EQ(stats["groups"][0]["metrics"]["rmse_mm"]["mean"].as<double>(),
                   sweep_statistics(plan, results)[0].metrics[1].mean);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace duav

TEST(CsvField, QuotesOnlyWhatRfc4180Requires) {
  // The sweep's runs.csv and stats.csv and the comparison's table carry arm names, outcomes and
  // keys that may hold any of these.
  EXPECT_EQ(duav::csv_field("sim_pid"), "sim_pid");
  EXPECT_EQ(duav::csv_field(""), "");
  EXPECT_EQ(duav::csv_field("a,b"), "\"a,b\"");
  EXPECT_EQ(duav::csv_field("aborted: \"x\""), "\"aborted: \"\"x\"\"\"");
  EXPECT_EQ(duav::csv_field("two\nlines"), "\"two\nlines\"");
}
