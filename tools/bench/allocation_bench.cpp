// tandem-bench-allocation: the allocation's compute time against the number of quadrotors N
// (control::Allocator::allocate, the weighted pseudo-inverse with desaturation that the
// allocator service runs once per step). Prints one JSON object; a benchmark, not a test.
//
//   tandem-bench-allocation [--n 2,4,8,16] [--iterations K]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "tandem/control/allocation.hpp"

namespace {

[[noreturn]] void usage(const char* prog, const std::string& error) {
  std::FILE* out = error.empty() ? stdout : stderr;
  if (!error.empty()) std::fprintf(out, "%s: %s\n", prog, error.c_str());
  std::fprintf(out,
               "usage: %s [--n LIST] [--iterations K]\n"
               "  Times control::Allocator::allocate for each N in LIST (comma separated, 2..%d,\n"
               "  default 2,4,8,16), K calls each (default 200000), and prints JSON: ns per call.\n"
               "  The quadrotors sit evenly along the beam (body y in [-1, 1] m).\n",
               prog, tandem::control::kMaxUavs);
  std::exit(error.empty() ? 0 : 2);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> ns{2, 4, 8, 16};
  long iterations = 200000;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "-h" || arg == "--help") usage(argv[0], "");
    if (i + 1 >= argc) usage(argv[0], arg + " needs a value (or is unknown)");
    const std::string value = argv[++i];
    if (arg == "--n") {
      ns.clear();
      std::stringstream ss(value);
      for (std::string item; std::getline(ss, item, ',');) {
        char* end = nullptr;
        const long n = std::strtol(item.c_str(), &end, 10);
        if (item.empty() || *end != '\0' || n < 2 || n > tandem::control::kMaxUavs) {
          usage(argv[0], "--n '" + value + "': '" + item + "' is not an integer from 2 to " +
                             std::to_string(tandem::control::kMaxUavs));
        }
        ns.push_back(static_cast<int>(n));
      }
    } else if (arg == "--iterations") {
      char* end = nullptr;
      iterations = std::strtol(value.c_str(), &end, 10);
      if (value.empty() || *end != '\0' || iterations < 1) usage(argv[0], "--iterations '" + value + "': expected an integer >= 1");
    } else {
      usage(argv[0], "unknown option '" + arg + "'");
    }
  }
  std::printf("{\"iterations\": %ld, \"allocate_ns\": {", iterations);
  for (std::size_t j = 0; j < ns.size(); ++j) {
    const int n = ns[j];
    tandem::control::VehicleParams vehicle;
    vehicle.attachment_points_m.clear();
    for (int i = 0; i < n; ++i) vehicle.attachment_points_m.emplace_back(0.0, 1.0 - 2.0 * i / (n - 1), 0.0);
    vehicle.inertia_kgm2.reset();   // derived from the geometry
    const tandem::control::Allocator allocator(vehicle, tandem::control::AllocationParams{});
    const double hover_n = vehicle.total_mass_kg() * vehicle.gravity_mps2;
    double checksum = 0;
    const auto start = std::chrono::steady_clock::now();
    for (long k = 0; k < iterations; ++k) {
      // A slowly varying request, so that the compiler cannot hoist the call out of the loop.
      const double s = 1e-3 * static_cast<double>(k % 1000);
      const tandem::control::Vec4 wrench(hover_n * (1.0 + 0.1 * s), 0.2 * s, -0.1 * s, 0.01 * s);
      checksum += allocator.allocate(wrench).u_d(0);
    }
    const double ns_per = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - start).count() /
                          static_cast<double>(iterations);
    std::printf("%s\"%d\": %.1f", j ? ", " : "", n, ns_per);
    if (checksum == 0.123456789) std::printf(" ");   // keeps the results alive
  }
  std::printf("}}\n");
  return 0;
}
