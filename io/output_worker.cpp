#include "io/output_worker.hpp"

#include <omp.h>

#include <chrono>
#include <utility>

namespace shoal::sim {

OutputWorker::OutputWorker(std::function<void(std::uint64_t)> after_job)
    : after_job_(std::move(after_job)), thread_([this, threads = omp_get_max_threads()] {
        omp_set_num_threads(threads);  // the run's --threads, for the writers' parallel parts too
        loop();
      }) {}

OutputWorker::~OutputWorker() {
  {
    std::lock_guard<std::mutex> lock(m_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void OutputWorker::rethrow_locked(std::unique_lock<std::mutex>& lock) {
  if (!error_) return;
  const std::exception_ptr e = error_;
  lock.unlock();
  std::rethrow_exception(e);
}

std::uint64_t OutputWorker::submit(std::shared_future<void> ready, std::function<void()> job) {
  std::unique_lock<std::mutex> lock(m_);
  rethrow_locked(lock);
  jobs_.push_back({std::move(ready), std::move(job)});
  const std::uint64_t seq = ++submitted_;
  lock.unlock();
  cv_.notify_all();
  return seq;
}

void OutputWorker::wait_idle() {
  std::unique_lock<std::mutex> lock(m_);
  cv_.wait(lock, [&] { return error_ || (jobs_.empty() && !running_); });
  rethrow_locked(lock);
}

double OutputWorker::busy_seconds() const {
  std::lock_guard<std::mutex> lock(m_);
  return busy_;
}

void OutputWorker::loop() {
  std::unique_lock<std::mutex> lock(m_);
  for (;;) {
    cv_.wait(lock, [&] { return stop_ || !jobs_.empty(); });
    if (jobs_.empty()) return;  // stop_, nothing left
    Job job = std::move(jobs_.front());
    jobs_.pop_front();
    running_ = true;
    const std::uint64_t seq = ++done_;
    lock.unlock();
    if (job.ready.valid()) job.ready.wait();
    const auto t0 = std::chrono::steady_clock::now();
    std::exception_ptr failed;
    try {
      if (job.ready.valid()) job.ready.get();  // a broken promise (the backend gone) is an error
      job.run();
      after_job_(seq);
    } catch (...) {
      failed = std::current_exception();
    }
    const std::chrono::duration<double> spent = std::chrono::steady_clock::now() - t0;
    lock.lock();
    busy_ += spent.count();
    running_ = false;
    if (failed && !error_) error_ = failed;
    if (error_) jobs_.clear();  // the jobs after a failed one are not run
    cv_.notify_all();
  }
}

}  // namespace shoal::sim
