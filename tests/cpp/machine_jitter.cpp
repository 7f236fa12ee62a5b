// The machine's own tail, for reading the hardware call's: a fixed, allocation-free computation
// of about an exoskeleton AFRBC step's length (two 16x16 matrix products, ~3 us), timed 10^6
// times back to back as `elregion bench` times the hardware call (its --rt-steps). Nothing here
// depends on elregion: a tail far above 3x the median is the machine's (preemption, frequency),
// not the controller's. Built with tests/cpp (target machine_jitter), or alone:
//   g++ -O2 tests/cpp/machine_jitter.cpp -o machine_jitter && ./machine_jitter
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>
int main() {
  using Clock = std::chrono::steady_clock;
  const int N = 1000000;
  std::vector<double> t(N);
  double a[16][16], b[16][16], c[16][16];
  for (int i = 0; i < 16; ++i)
    for (int j = 0; j < 16; ++j) { a[i][j] = 1.0 / (i + j + 1); b[i][j] = (i == j); c[i][j] = 0; }
  volatile double sink = 0;
  for (int k = -2000; k < N; ++k) {
    auto s = Clock::now();
    for (int r = 0; r < 2; ++r)
      for (int i = 0; i < 16; ++i)
        for (int j = 0; j < 16; ++j) {
          double acc = 0;
          for (int l = 0; l < 16; ++l) acc += a[i][l] * b[l][j];
          c[i][j] = acc + 1e-9 * c[i][j];
        }
    sink = sink + c[3][4];
    auto e = Clock::now();
    if (k >= 0) t[k] = std::chrono::duration<double, std::micro>(e - s).count();
  }
  std::sort(t.begin(), t.end());
  double med = t[N / 2], p99 = t[(long)(0.99 * N)], p999 = t[(long)(0.999 * N)];
  std::printf("median %.2f us, p99 %.2f, p99.9 %.2f (%.1f x median), max %.0f us\n", med, p99, p999,
              p999 / med, t[N - 1]);
}
