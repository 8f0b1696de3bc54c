#include "mpi_experiment.h"

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <thread>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/file_io.h"

#include "command.h"

#ifdef ATC_HAVE_MPI
#define OMPI_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace atc::app {
namespace {

namespace fs = std::filesystem;

fs::path RankDir(const std::string& out_dir, int rank, int size) {
  return fs::path(out_dir) / "ranks" / (std::to_string(rank + 1) + "_of_" + std::to_string(size));
}

#ifdef ATC_HAVE_MPI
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

// Finished trials of every rank, read from their results.json (the ranks
// share DIR): the progress line of rank 0 sums all ranks without messages.
int TrialsDone(const std::string& out_dir, int size) {
  int done = 0;
  for (int r = 0; r < size; ++r) {
    const fs::path path = RankDir(out_dir, r, size) / "results.json";
    try {
      if (fs::exists(path)) {
        done += static_cast<int>(nlohmann::json::parse(ReadFileToString(path)).at("trials").size());
      }
    } catch (const std::exception&) {
      // Rewritten atomically, so never half; a vanished file counts 0 this time.
    }
  }
  return done;
}

// Rank 0's progress line, once a second until stopped.
class RanksProgress {
 public:
  RanksProgress(std::string out_dir, int size, int total)
      : out_dir_(std::move(out_dir)), size_(size), total_(total), thread_([this] { Loop(); }) {}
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
    const int done = TrialsDone(out_dir_, size_);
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
  std::string out_dir_;
  int size_, total_;
  int first_{-1};
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_{false};
  std::thread thread_;
};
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
  throw WorkFailed("started by an MPI launcher with " + std::to_string(LauncherWorldSize()) +
                   " ranks, but this atc was built without MPI (configure with "
                   "-DATC_WITH_MPI=ON), so every rank would run every trial");
#else
  ATC_THROW_UNLESS(options.shard.IsWhole(),
                   "--shard and mpirun do not mix: the ranks already split the trials");
  MpiSession mpi;
  const int rank = mpi.rank(), size = mpi.size();
  options.shard = {rank + 1, size};
  std::string error;
  bool complete = false;
  {
    std::optional<RanksProgress> line;
    if (rank == 0) {
      std::fprintf(stderr, "experiment '%s': %zu trials on %d ranks -> %s\n", config.name.c_str(),
                   experiment::EnumerateTrials(config).size(), size, out_dir.c_str());
      line.emplace(out_dir, size, static_cast<int>(experiment::EnumerateTrials(config).size()));
    }
    try {
      const auto results =
          experiment::RunExperiment(config, RankDir(out_dir, rank, size), options, {}, stop);
      complete = results.size() == experiment::ShardTrials(config, options.shard).size();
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
  if (rank != 0) return std::nullopt;
  std::vector<fs::path> dirs;
  for (int r = 0; r < size; ++r) dirs.push_back(RankDir(out_dir, r, size));
  return experiment::MergeShards(dirs, out_dir).trials;
#endif
}

}  // namespace atc::app
