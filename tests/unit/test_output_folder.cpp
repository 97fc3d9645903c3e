// OutputFolder: one run per folder (flock), and what an earlier run left is removed (a
// simulation, a record of no tick) or moved to previous/<run id>/ (anything else), before the new
// run writes. flock locks belong to an open file description, so a second claim from this same
// process conflicts exactly as a second duav_run would.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "duav/error.hpp"
#include "duav/output.hpp"
#include "duav/output_folder.hpp"
#include "duav/telemetry.hpp"

namespace duav {
namespace {

namespace fs = std::filesystem;

class OutputFolderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("duav_output_folder_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    dir_ = (root_ / "run").string();
  }
  void TearDown() override { fs::remove_all(root_); }

  static void write(const fs::path& p, const std::string& text) {
    fs::create_directories(p.parent_path());
    std::ofstream(p) << text;
  }
  static std::string read(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  /// A record as run_experiment leaves it, with summary.json made by summary_to_json.
  void leave_record(bool rig, std::int64_t ticks, const std::string& run_id) {
    RunInfo info;
    info.run_id = run_id;
    info.utime_is_wall_clock = rig;
    RunSummary summary;
    summary.ticks = ticks;
    write(fs::path(dir_) / "summary.json", summary_to_json(info, summary));
    write(fs::path(dir_) / "timeseries.csv", "csv of " + run_id);
    write(fs::path(dir_) / "run.lcmlog", "log of " + run_id);
  }
  bool has_run_files() const {
    for (const auto& f : run_output_files()) {
      if (fs::exists(fs::path(dir_) / f)) return true;
    }
    return false;
  }

  fs::path root_;
  std::string dir_;
};

TEST_F(OutputFolderTest, SecondClaimIsRefusedWhileTheFirstHoldsIt) {
  {
    const OutputFolder first = OutputFolder::claim(dir_);
    EXPECT_EQ(read(fs::path(dir_) / kOutputLockFile), "pid " + std::to_string(::getpid()) + "\n");
    try {
      OutputFolder::claim(dir_);
      FAIL() << "expected the second claim to be refused";
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.file(), dir_);
      EXPECT_NE(std::string(e.what()).find("is in use by another run (pid " +
                                           std::to_string(::getpid()) + ")"),
                std::string::npos)
          << e.what();
    }
  }
  // Released with the first: the folder can be claimed again.
  EXPECT_NO_THROW(OutputFolder::claim(dir_));
}

TEST_F(OutputFolderTest, SimulationRecordIsRemoved) {
  leave_record(false, 1000, "sim-20260101T000000Z-s1");
  const OutputFolder f = OutputFolder::claim(dir_);
  EXPECT_EQ(f.moved_to(), "");
  EXPECT_FALSE(has_run_files());
  EXPECT_FALSE(fs::exists(fs::path(dir_) / kPreviousRunsFolder));
}

TEST_F(OutputFolderTest, FlightRecordIsMovedAsideByteForByte) {
  leave_record(true, 15000, "hw-20260101T000000Z-s1");
  const std::string summary = read(fs::path(dir_) / "summary.json");
  const OutputFolder f = OutputFolder::claim(dir_);
  const fs::path kept = fs::path(dir_) / kPreviousRunsFolder / "hw-20260101T000000Z-s1";
  EXPECT_EQ(f.moved_to(), kept.string());
  EXPECT_FALSE(has_run_files());
  EXPECT_EQ(read(kept / "summary.json"), summary);
  EXPECT_EQ(read(kept / "timeseries.csv"), "csv of hw-20260101T000000Z-s1");
  EXPECT_EQ(read(kept / "run.lcmlog"), "log of hw-20260101T000000Z-s1");
}

TEST_F(OutputFolderTest, RigRecordOfNoTickIsRemoved) {
  // A --hw run that could not open its device: nothing but the failure.
  leave_record(true, 0, "hw-20260101T000000Z-s1");
  EXPECT_EQ(OutputFolder::claim(dir_).moved_to(), "");
  EXPECT_FALSE(has_run_files());
}

TEST_F(OutputFolderTest, SameRunIdTwiceGetsASuffix) {
  leave_record(true, 10, "hw-x");
  OutputFolder::claim(dir_);
  leave_record(true, 20, "hw-x");
  const OutputFolder f = OutputFolder::claim(dir_);
  EXPECT_EQ(f.moved_to(), (fs::path(dir_) / kPreviousRunsFolder / "hw-x-2").string());
  EXPECT_EQ(read(fs::path(dir_) / kPreviousRunsFolder / "hw-x" / "run.lcmlog"), "log of hw-x");
}

TEST_F(OutputFolderTest, RecordWithoutReadableSummaryIsKept) {
  // A killed run (no summary.json), and a torn summary.json: neither can be told from a flight.
  write(fs::path(dir_) / "timeseries.csv", "partial");
  const std::string moved = OutputFolder::claim(dir_).moved_to();
  EXPECT_EQ(fs::path(moved).parent_path().filename(), kPreviousRunsFolder);
  EXPECT_EQ(fs::path(moved).filename().string().rfind("unfinished-", 0), 0u) << moved;
  EXPECT_EQ(read(fs::path(moved) / "timeseries.csv"), "partial");

  write(fs::path(dir_) / "summary.json", "{\"process\": \"simulation\", \"ticks\"");
  const std::string moved_torn = OutputFolder::claim(dir_).moved_to();
  EXPECT_NE(moved_torn, "");
  EXPECT_EQ(read(fs::path(moved_torn) / "summary.json"), "{\"process\": \"simulation\", \"ticks\"");
}

TEST_F(OutputFolderTest, RunIdFromTheFileCannotLeaveTheFolder) {
  leave_record(true, 10, "../../escape");
  const std::string moved = OutputFolder::claim(dir_).moved_to();
  EXPECT_EQ(fs::path(moved).parent_path(), fs::path(dir_) / kPreviousRunsFolder);
  EXPECT_EQ(fs::path(moved).filename(), ".._.._escape");
  EXPECT_FALSE(fs::exists(root_.parent_path() / "escape"));
}

TEST_F(OutputFolderTest, FolderThatCannotBeCreatedIsAConfigError) {
  write(root_ / "a_file", "x");
  try {
    OutputFolder::claim((root_ / "a_file" / "sub").string());
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), (root_ / "a_file" / "sub").string());
    EXPECT_NE(std::string(e.what()).find("cannot create the output folder"), std::string::npos);
  }
}

}  // namespace
}  // namespace duav
