// certificate_bench: the time to draw an acceptance certificate's PDF (limit: 1 s), for a
// typical acceptance (24 results, 2 runs) and a large one (200 results), plus signing, HTML and
// verification. Prints the median of several renders and its ratio to the limit.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "certificate/document.hpp"
#include "certificate/html.hpp"
#include "certificate/pdf.hpp"
#include "certificate/signature.hpp"
#include "certificate/testing/support.hpp"
#include "certificate/verify.hpp"

namespace {

using namespace fogrig::certificate;
using Clock = std::chrono::steady_clock;

template <typename F>
double median_ms(int n, F&& f) {
  std::vector<double> t;
  for (int i = 0; i < n; ++i) {
    const auto t0 = Clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

}  // namespace

int main() {
  const auto key = StationKey::generate();
  constexpr double kLimitMs = 1000.0;
  for (const int results : {24, 200}) {
    const auto doc =
        sign_document(build_certificate(testing::context(), testing::acceptance_record(results, true)), key);
    std::size_t bytes = 0;
    const double pdf = median_ms(9, [&] { bytes = render_pdf(doc).size(); });
    const double html = median_ms(9, [&] { (void)render_html(doc); });
    const double sign = median_ms(9, [&] { (void)sign_document(doc, key); });
    const double verify = median_ms(9, [&] { (void)verify_certificate(doc); });
    std::printf(
        "certificate with %3d results: PDF %.1f ms (%zu bytes) = %.3f of the 1 s limit; HTML %.2f ms; "
        "sign %.2f ms; verify %.2f ms\n",
        results, pdf, bytes, pdf / kLimitMs, html, sign, verify);
  }
  return 0;
}
