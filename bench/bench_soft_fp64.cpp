// The cost of kernels/soft_fp64.hpp's correctly rounded division and sqrt (mul and add only)
// against the hardware's on the CPU, per operation over 4096 operands (random mantissas over a
// wide exponent range): what a device that needs the software routines pays per / and sqrt.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <vector>

#include "kernels/soft_fp64.hpp"

namespace {

constexpr std::size_t kOperands = 4096;

std::vector<double> operands(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> e(-300, 300);
  std::vector<double> v(kOperands);
  for (double& x : v) x = std::ldexp(1.0 + static_cast<double>(rng() >> 12) * 0x1p-52, e(rng));
  return v;
}

template <class F>
void run(benchmark::State& state, F op, bool binary) {
  const std::vector<double> a = operands(1), b = operands(2);
  std::vector<double> out(kOperands);
  for (auto _ : state) {
    for (std::size_t i = 0; i < kOperands; ++i) out[i] = binary ? op(a[i], b[i]) : op(a[i], 0.0);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kOperands));
}

void BM_HardwareDiv(benchmark::State& s) {
  run(
      s, [](double x, double y) { return x / y; }, true);
}
void BM_SoftDiv(benchmark::State& s) { run(s, shoal::kernels::soft_div, true); }
void BM_HardwareSqrt(benchmark::State& s) {
  run(
      s, [](double x, double) { return std::sqrt(x); }, false);
}
void BM_SoftSqrt(benchmark::State& s) {
  run(
      s, [](double x, double) { return shoal::kernels::soft_sqrt(x); }, false);
}

BENCHMARK(BM_HardwareDiv);
BENCHMARK(BM_SoftDiv);
BENCHMARK(BM_HardwareSqrt);
BENCHMARK(BM_SoftSqrt);

}  // namespace

BENCHMARK_MAIN();
