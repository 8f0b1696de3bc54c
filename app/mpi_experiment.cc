#include "mpi_experiment.h"

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"
#include "atc/common/json_fields.h"

#include "command.h"

#ifdef ATC_HAVE_MPI
#define OMPI_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace atc::app {
namespace {

namespace fs = std::filesystem;

#ifdef ATC_HAVE_MPI
fs::path RankDir(const std::string& out_dir, int rank, int size) {
  return fs::path(out_dir) / "ranks" / (std::to_string(rank + 1) + "_of_" + std::to_string(size));
}

// MPI_Init .. MPI_Finalize, also when an exception leaves the run.
class MpiSession {
 public:
  MpiSession() {
    ATC_THROW_UNLESS(MPI_Init(nullptr, nullptr) == MPI_SUCCESS, "MPI_Init failed");
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
  }
  ~MpiSession() { MPI_Finalize(); }
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  int rank() const { return rank_; }
  int size() const { return size_; }

 private:
  int rank_{0}, size_{1};
};

// Finished trials of every rank, read from their results.json files (the
// ranks share DIR): the progress line of rank 0 sums all ranks without messages.
// A file that cannot be read counts 0 and its error (naming the file and the
// field) goes to `problem`, so that the count is never silently short.
int TrialsDone(const std::vector<fs::path>& files, std::string* problem) {
  int done = 0;
  for (const auto& path : files) {
    try {
      if (fs::exists(path)) {
        const auto results =
            ParseExternalJson<nlohmann::json>(ReadFileToString(path), path.string());
        done += static_cast<int>(JsonFields(results, path.string()).Objects("trials").size());
      }
    } catch (const std::exception& e) {
      // Rewritten atomically, so never half; a vanished file counts 0 this time.
      if (problem->empty()) *problem = e.what();
    }
  }
  return done;
}

// Rank 0's progress line, once a second until stopped.
class RanksProgress {
 public:
  RanksProgress(std::vector<fs::path> files, int size, int total)
      : files_(std::move(files)), size_(size), total_(total), thread_([this] { Loop(); }) {}
  ~RanksProgress() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      done_ = true;
    }
    cv_.notify_all();
    thread_.join();
    Print();
    std::fprintf(stderr, "\n");
  }
  RanksProgress(const RanksProgress&) = delete;
  RanksProgress& operator=(const RanksProgress&) = delete;

 private:
  void Loop() {
    std::unique_lock<std::mutex> lock(mu_);
    while (!cv_.wait_for(lock, std::chrono::seconds(1), [this] { return done_; })) Print();
  }
  void Print() {
    std::string problem;
    const int done = TrialsDone(files_, &problem);
    if (!problem.empty() && problem != last_problem_) {
      std::fprintf(stderr, "\nprogress: %s\n", problem.c_str());
      last_problem_ = problem;
    }
    if (first_ < 0) first_ = done;
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    char eta[32] = "?";
    if (done > first_)
      std::snprintf(eta, sizeof(eta), "%.0f s", elapsed / (done - first_) * (total_ - done));
    std::fprintf(stderr, "\r%d ranks: %d/%d trials, elapsed %.0f s, ETA %s   ", size_, done, total_,
                 elapsed, eta);
    std::fflush(stderr);
  }
  std::vector<fs::path> files_;
  int size_, total_;
  int first_{-1};
  std::string last_problem_;  // Printed once, not every second.
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_{false};
  std::thread thread_;
};

// What a rank runs: its shard into its directory; true when every trial of the
// shard finished.
using RankRun = std::function<bool(const experiment::Shard& shard, const fs::path& rank_dir)>;

// Runs `run` on every rank with shard rank+1/size, rank 0 printing `banner`
// and the progress line over `results_files` of every rank's directory.
// Returns on every rank once all finished. @throws WorkFailed when one did not.
void RunRanks(const MpiSession& mpi, const std::string& out_dir, const std::string& banner,
              int total, const std::function<std::vector<fs::path>(const fs::path&)>& results_files,
              const RankRun& run) {
  const int rank = mpi.rank(), size = mpi.size();
  std::string error;
  bool complete = false;
  {
    std::optional<RanksProgress> line;
    if (rank == 0) {
      std::fprintf(stderr, "%s\n", banner.c_str());
      std::vector<fs::path> files;
      for (int r = 0; r < size; ++r) {
        for (auto& f : results_files(RankDir(out_dir, r, size))) files.push_back(std::move(f));
      }
      line.emplace(std::move(files), size, total);
    }
    try {
      complete = run({rank + 1, size}, RankDir(out_dir, rank, size));
    } catch (const std::exception& e) {
      error = e.what();
    }
    int ok = complete ? 1 : 0, all_ok = 0;
    MPI_Allreduce(&ok, &all_ok, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    complete = all_ok == 1;
  }
  if (!error.empty()) std::fprintf(stderr, "rank %d: %s\n", rank, error.c_str());
  if (!complete) {
    if (rank == 0) {
      std::fprintf(stderr,
                   "not every rank finished: the finished trials are kept under %s/ranks; rerun "
                   "with --resume and the same -n %d\n",
                   out_dir.c_str(), size);
    }
    throw WorkFailed(error.empty() ? "interrupted" : "rank " + std::to_string(rank) + " failed");
  }
}

std::vector<fs::path> RankDirs(const std::string& out_dir, int size) {
  std::vector<fs::path> dirs;
  for (int r = 0; r < size; ++r) dirs.push_back(RankDir(out_dir, r, size));
  return dirs;
}
#endif

#ifndef ATC_HAVE_MPI
[[noreturn]] void NoMpi() {
  throw WorkFailed("started by an MPI launcher with " + std::to_string(LauncherWorldSize()) +
                   " ranks, but this atc was built without MPI (configure with "
                   "-DATC_WITH_MPI=ON), so every rank would run every trial");
}
#endif

}  // namespace

int LauncherWorldSize() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"}) {
    const char* value = std::getenv(name);
    if (value == nullptr) continue;
    const int n = std::atoi(value);
    if (n > 1) return n;
  }
  return 1;
}

std::optional<std::vector<experiment::TrialResult>> RunExperimentOnRanks(
    const experiment::ExperimentConfig& config, const std::string& out_dir,
    experiment::RunnerOptions options, std::atomic<bool>* stop) {
#ifndef ATC_HAVE_MPI
  (void)config;
  (void)out_dir;
  (void)options;
  (void)stop;
  NoMpi();
#else
  ATC_THROW_UNLESS(options.shard.IsWhole(),
                   "--shard and mpirun do not mix: the ranks already split the trials");
  MpiSession mpi;
  const std::size_t total = experiment::EnumerateTrials(config).size();
  const std::string banner = "experiment '" + config.name + "': " + std::to_string(total) +
                             " trials on " + std::to_string(mpi.size()) + " ranks -> " + out_dir;
  RunRanks(
      mpi, out_dir, banner, static_cast<int>(total),
      [](const fs::path& dir) { return std::vector<fs::path>{dir / "results.json"}; },
      [&](const experiment::Shard& shard, const fs::path& dir) {
        options.shard = shard;
        const auto results = experiment::RunExperiment(config, dir, options, {}, stop);
        return results.size() == experiment::ShardTrials(config, shard).size();
      });
  if (mpi.rank() != 0) return std::nullopt;
  return experiment::MergeShards(RankDirs(out_dir, mpi.size()), out_dir).trials;
#endif
}

std::optional<experiment::StudyMergeResult> RunStudyOnRanks(
    const experiment::ExperimentConfig& config, const std::string& out_dir,
    experiment::StudyOptions options, const std::string& reference_dir, std::atomic<bool>* stop) {
#ifndef ATC_HAVE_MPI
  (void)config;
  (void)out_dir;
  (void)options;
  (void)reference_dir;
  (void)stop;
  NoMpi();
#else
  ATC_THROW_UNLESS(options.runner.shard.IsWhole(),
                   "--shard and mpirun do not mix: the ranks already split the trials");
  MpiSession mpi;
  const std::size_t total =
      experiment::EnumerateTrials(config).size() * static_cast<std::size_t>(options.replicates);
  const std::string banner = "study '" + config.name + "': " + std::to_string(options.replicates) +
                             " replicates, " + std::to_string(total) + " trials on " +
                             std::to_string(mpi.size()) + " ranks -> " + out_dir;
  const int replicates = options.replicates;
  RunRanks(
      mpi, out_dir, banner, static_cast<int>(total),
      [replicates](const fs::path& dir) {
        std::vector<fs::path> files;
        for (int k = 1; k <= replicates; ++k)
          files.push_back(experiment::ReplicateDir(dir, k) / "results.json");
        return files;
      },
      [&](const experiment::Shard& shard, const fs::path& dir) {
        options.runner.shard = shard;
        const auto results = experiment::RunStudy(config, dir, options, reference_dir, {}, stop);
        std::size_t done = 0;
        for (const auto& r : results) done += r.size();
        return done == experiment::StudyShardTrials(config, replicates, shard).size();
      });
  if (mpi.rank() != 0) return std::nullopt;
  return experiment::MergeStudyShards(RankDirs(out_dir, mpi.size()), out_dir, reference_dir);
#endif
}

}  // namespace atc::app
