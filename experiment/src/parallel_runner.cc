// The trial loop of an experiment: the trials of one shard, run on a pool of
// threads, results.json rewritten after each finished trial. See runner.h for
// why the trials can run in any order and on any thread.
#include <algorithm>
#include <charconv>
#include <filesystem>
#include <mutex>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"
#include "atc/common/json_fields.h"
#include "atc/experiment/runner.h"

#include "runner_internal.h"

namespace atc::experiment {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

bool SameTrial(const TrialResult& r, const TrialKey& k) {
  return r.geometry == k.geometry && r.mode == control::ToString(k.mode) && r.trial == k.trial;
}

std::string KeyOf(const TrialResult& r) {
  return r.geometry + " " + r.mode + " " + std::to_string(r.trial);
}

// A resumed directory must hold the shard asked for: trials of another slice
// would be kept and the slice's own never run (or run twice across shards).
void CheckResumedShard(const fs::path& out_dir, const Shard& shard) {
  const bool has_results = fs::exists(out_dir / "results.json");
  const bool has_marker = fs::exists(out_dir / kShardFileName);
  if (!has_results && !has_marker) return;
  const Shard found = ReadShardFile(out_dir);
  ATC_THROW_UNLESS(found.index == shard.index && found.count == shard.count,
                   out_dir.string() << ": cannot resume: it holds "
                                    << (found.IsWhole() ? std::string("a whole run")
                                                        : "shard " + ToString(found))
                                    << ", not "
                                    << (shard.IsWhole() ? std::string("a whole run")
                                                        : "shard " + ToString(shard))
                                    << "; use the same --shard or another --out");
}

// Every kept trial belongs to the slice, once.
void CheckKeptTrials(const std::vector<TrialResult>& kept, const std::vector<TrialKey>& slice,
                     const fs::path& out_dir, const Shard& shard) {
  std::set<std::string> seen;
  const std::string src = (out_dir / "results.json").string();
  for (const auto& r : kept) {
    ATC_THROW_UNLESS(seen.insert(KeyOf(r)).second,
                     src << ": cannot resume: trial " << KeyOf(r) << " appears twice");
    const bool in_slice =
        std::any_of(slice.begin(), slice.end(), [&](const TrialKey& k) { return SameTrial(r, k); });
    ATC_THROW_UNLESS(in_slice, src << ": cannot resume: trial " << KeyOf(r)
                                   << " is not one of shard " << ToString(shard));
  }
}

// The directory's state before any trial runs: the shard marker (none for a
// whole run), then results.json with the kept trials only. The marker comes
// first: a shard killed between the two writes still resumes as itself.
void PrepareRunDirectory(const ExperimentConfig& config, const std::vector<TrialResult>& kept,
                         const fs::path& out_dir, const Shard& shard, std::size_t slice_size) {
  const fs::path marker = out_dir / kShardFileName;
  if (shard.IsWhole()) {
    std::error_code ec;
    fs::remove(marker, ec);
    ATC_THROW_UNLESS(!ec, marker.string() << ": cannot remove: " << ec.message());
  } else {
    const json j = {{"index", shard.index}, {"count", shard.count}, {"trials", slice_size}};
    WriteFileAtomically(marker, j.dump(2) + "\n");
  }
  WriteResults(config, kept, out_dir);
}

}  // namespace

void Shard::Validate() const {
  ATC_THROW_UNLESS(
      count >= 1 && count <= kMaxShards && index >= 1 && index <= count,
      "shard " << index << "/" << count << ": expected K/N with 1 <= K <= N <= " << kMaxShards);
}

Shard ParseShard(std::string_view text) {
  const std::size_t slash = text.find('/');
  Shard s{0, 0};
  auto parse = [](std::string_view part, int* out) {
    if (part.empty() || part.front() == '+' || part.front() == '-') return false;
    const auto [ptr, ec] = std::from_chars(part.data(), part.data() + part.size(), *out);
    return ec == std::errc() && ptr == part.data() + part.size();
  };
  const bool ok = slash != std::string_view::npos && parse(text.substr(0, slash), &s.index) &&
                  parse(text.substr(slash + 1), &s.count);
  ATC_THROW_UNLESS(ok, "shard '" << text << "': expected K/N, e.g. 2/8");
  try {
    s.Validate();
  } catch (const Error&) {
    ATC_THROW_UNLESS(
        false, "shard '" << text << "': expected K/N with 1 <= K <= N <= " << Shard::kMaxShards);
  }
  return s;
}

std::string ToString(const Shard& shard) {
  return std::to_string(shard.index) + "/" + std::to_string(shard.count);
}

void RunnerOptions::Validate() const {
  ATC_THROW_UNLESS(jobs >= 0 && jobs <= kMaxJobs,
                   "experiment: jobs = " << jobs << " out of [0, " << kMaxJobs << "]");
  shard.Validate();
}

int ResolveJobs(int jobs) {
  if (jobs > 0) return jobs;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

std::string TrialKey::ToString() const {
  return geometry + " " + std::string(control::ToString(mode)) + " " + std::to_string(trial);
}

std::vector<TrialKey> EnumerateTrials(const ExperimentConfig& config) {
  std::vector<TrialKey> out;
  for (const auto& g : config.geometries) {
    for (int t = 1; t <= config.trials; ++t) {
      for (auto m : config.modes) out.push_back({g, m, t});
    }
  }
  return out;
}

std::vector<TrialKey> ShardTrials(const ExperimentConfig& config, const Shard& shard) {
  shard.Validate();
  const std::vector<TrialKey> all = EnumerateTrials(config);
  std::vector<TrialKey> out;
  for (std::size_t i = static_cast<std::size_t>(shard.index - 1); i < all.size();
       i += static_cast<std::size_t>(shard.count)) {
    out.push_back(all[i]);
  }
  return out;
}

Shard ReadShardFile(const fs::path& dir) {
  const fs::path path = dir / kShardFileName;
  if (!fs::exists(path)) return Shard{};
  const std::string src = path.string();
  const json j = ParseExternalJson<json>(ReadFileToString(path), src);
  return internal::ReadShardFields(JsonFields(j, src));
}

namespace {

// One experiment of a pool run: its directory, the trials kept or finished
// (canonical order) and the trials still to run.
struct Batch {
  const ExperimentConfig* config{nullptr};
  fs::path out_dir;
  std::vector<TrialResult> done;
  std::vector<TrialKey> todo;
};

// Checks a batch's directory for a resume, keeps its finished trials and
// writes its starting state; `slice` are the trials it must end with.
Batch PrepareBatch(const ExperimentConfig& config, const fs::path& out_dir, const Shard& shard,
                   bool resume) {
  const std::vector<TrialKey> slice = ShardTrials(config, shard);
  Batch b;
  b.config = &config;
  b.out_dir = out_dir;
  if (resume) {
    CheckResumedShard(out_dir, shard);
    b.done = ReadFinishedTrials(config, out_dir);
    CheckKeptTrials(b.done, slice, out_dir, shard);
  }
  std::sort(b.done.begin(), b.done.end(), internal::TrialBefore);
  PrepareRunDirectory(config, b.done, out_dir, shard, slice.size());
  for (const auto& k : slice) {
    if (std::none_of(b.done.begin(), b.done.end(),
                     [&](const TrialResult& r) { return SameTrial(r, k); }))
      b.todo.push_back(k);
  }
  return b;
}

// Runs the todo trials of every batch from one flat list (batch by batch, so
// that an interrupted run leaves the first batches complete) on one pool, so
// the threads stay busy across batches. Each batch's results.json is
// rewritten after each of its trials.
void RunPool(std::vector<Batch>& batches, int jobs, const RunProgressCallback& progress,
             std::atomic<bool>* stop) {
  struct Job {
    std::size_t batch;
    TrialKey key;
  };
  std::vector<Job> todo;
  RunProgress state;
  for (std::size_t i = 0; i < batches.size(); ++i) {
    for (const auto& k : batches[i].todo) todo.push_back({i, k});
    state.done += static_cast<int>(batches[i].done.size());
    state.total += static_cast<int>(batches[i].done.size() + batches[i].todo.size());
  }
  const int workers = std::min(ResolveJobs(jobs), static_cast<int>(todo.size()));
  state.kept = state.done;
  state.jobs = std::max(1, workers);
  if (progress) progress(state);

  // Guards next, every batch's done, state, first_error and the writes of results.json.
  std::mutex mu;
  std::size_t next = 0;
  std::string first_error;
  auto worker = [&] {
    for (;;) {
      Job job;
      {
        std::lock_guard<std::mutex> lock(mu);
        if (next >= todo.size() || !first_error.empty() || (stop != nullptr && stop->load()))
          return;
        job = todo[next++];
        ++state.running;
      }
      Batch& b = batches[job.batch];
      TrialResult r;
      std::string error;
      try {
        r = RunTrial(*b.config, job.key.geometry, job.key.mode, job.key.trial, b.out_dir);
      } catch (const std::exception& e) {
        error = job.key.ToString() + ": " + e.what();
        if (batches.size() > 1) error = b.out_dir.string() + ": " + error;
      }
      std::lock_guard<std::mutex> lock(mu);
      --state.running;
      if (error.empty()) {
        try {
          b.done.insert(std::upper_bound(b.done.begin(), b.done.end(), r, internal::TrialBefore),
                        r);
          WriteResults(*b.config, b.done, b.out_dir);
          ++state.done;
          state.last = &r;
          if (progress) progress(state);
        } catch (const std::exception& e) {
          error = e.what();
        }
        state.last = nullptr;
      }
      if (!error.empty() && first_error.empty()) first_error = error;
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(std::max(0, workers)));
  for (int i = 0; i < workers; ++i) pool.emplace_back(worker);
  for (auto& th : pool) th.join();
  ATC_THROW_UNLESS(first_error.empty(), first_error);
}

}  // namespace

std::vector<TrialResult> RunExperiment(const ExperimentConfig& config, const fs::path& out_dir,
                                       const RunnerOptions& options,
                                       const RunProgressCallback& progress,
                                       std::atomic<bool>* stop) {
  config.Validate();
  options.Validate();
  std::vector<Batch> batches;
  batches.push_back(PrepareBatch(config, out_dir, options.shard, options.resume));
  RunPool(batches, options.jobs, progress, stop);
  return std::move(batches.front().done);
}

std::vector<std::vector<TrialResult>> RunExperiments(const std::vector<RunSpec>& runs,
                                                     const RunnerOptions& options,
                                                     const RunProgressCallback& progress,
                                                     std::atomic<bool>* stop) {
  options.Validate();
  ATC_THROW_UNLESS(options.shard.IsWhole(), "experiment: a batch of runs takes no shard (got "
                                                << ToString(options.shard) << ")");
  for (const auto& r : runs) {
    r.config.Validate();
    r.shard.Validate();
  }
  std::vector<Batch> batches;
  batches.reserve(runs.size());
  for (const auto& r : runs)
    batches.push_back(PrepareBatch(r.config, r.out_dir, r.shard, options.resume));
  RunPool(batches, options.jobs, progress, stop);
  std::vector<std::vector<TrialResult>> out;
  out.reserve(batches.size());
  for (auto& b : batches) out.push_back(std::move(b.done));
  return out;
}

std::vector<TrialResult> RunExperiment(const ExperimentConfig& config, const fs::path& out_dir,
                                       bool resume, const Progress& progress,
                                       std::atomic<bool>* stop) {
  RunnerOptions options;
  options.resume = resume;
  RunProgressCallback adapter;
  if (progress) {
    adapter = [&progress](const RunProgress& p) {
      if (p.last != nullptr) progress(p.done, p.total, *p.last);
    };
  }
  return RunExperiment(config, out_dir, options, adapter, stop);
}

}  // namespace atc::experiment
