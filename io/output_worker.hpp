#pragma once
// The run's output thread: formats and writes rows (agents, predator, metrics) in the order they
// were handed in, while the run's thread steps on. A failed job (a full disk, say) stops the
// jobs after it; its exception is thrown again on the run's thread at the next submit() or
// wait_idle(), so the run fails with the same one-line error as when it wrote in line.
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <future>
#include <mutex>
#include <thread>

namespace shoal::sim {

class OutputWorker {
 public:
  /// The output thread's OpenMP teams are as wide as the constructing thread's.
  /// `after_job` runs on the output thread after every job, with the job's sequence number (1, 2,
  /// ...): where the files stand then (RunOutputs records it for cut-backs).
  explicit OutputWorker(std::function<void(std::uint64_t)> after_job);
  /// Finishes the jobs handed in (an error among them is dropped: the run is failing already).
  ~OutputWorker();
  OutputWorker(const OutputWorker&) = delete;
  OutputWorker& operator=(const OutputWorker&) = delete;

  /// Queues `job`, to run once `ready` is (when valid: a snapshot's copy in flight; the wait is
  /// not counted as busy); returns its sequence number. Throws the error of a job that failed.
  std::uint64_t submit(std::shared_future<void> ready, std::function<void()> job);
  /// Returns when every job handed in is done. Throws the error of a job that failed.
  void wait_idle();
  /// Sequence number of the last job handed in (0: none).
  std::uint64_t submitted() const { return submitted_; }
  /// Seconds the output thread has spent on jobs.
  double busy_seconds() const;

 private:
  void loop();
  void rethrow_locked(std::unique_lock<std::mutex>& lock);

  std::function<void(std::uint64_t)> after_job_;
  mutable std::mutex m_;
  std::condition_variable cv_;
  struct Job {
    std::shared_future<void> ready;
    std::function<void()> run;
  };
  std::deque<Job> jobs_;
  std::uint64_t submitted_ = 0, done_ = 0;
  bool running_ = false, stop_ = false;
  std::exception_ptr error_;
  double busy_ = 0;
  std::thread thread_;  // last: it starts once everything above is built
};

}  // namespace shoal::sim
