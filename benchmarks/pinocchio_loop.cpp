// Pinocchio at its best, as a compiled loop: the batch yardstick of benchmarks/bench.py.
//
// Reads a Pinocchio model saved by its Python bindings (Model.saveToText) and N states
// (q, v, a, tau: float64, row-major (N, nv) each, one after the other), writes the results of
// the first CHECK states of every algorithm (float64, in the order of ALGORITHMS in
// pinocchio_cpp.py) to the check file, for the agreement test that runs before any timing,
// and prints `ready`. Then, for each line `<name> <budget>` read from its standard input, it
// runs that algorithm over the N states in a plain C++ loop, pass after pass until `budget`
// seconds have gone by, and prints the seconds per state of the fastest pass. The benchmark asks
// for one such loop per round, in turn with its own timed loops, so that a change of the
// machine's speed weighs on both sides of a ratio alike. It exits at the end of its input.
//
// Built by benchmarks/pinocchio_cpp.py with -O3 -march=native against the headers of the `pin`
// wheel and Eigen from `cmeel-eigen`:
//   pinocchio_loop MODEL.txt STATES.bin N CHECK CHECK_OUT.bin TOOL_FRAME

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

using Clock = std::chrono::steady_clock;

int main(int argc, char **argv) {
    if (argc != 7) {
        std::fprintf(stderr, "usage: %s MODEL STATES N CHECK CHECK_OUT TOOL_FRAME\n", argv[0]);
        return 2;
    }
    pinocchio::Model model;
    model.loadFromText(argv[1]);
    pinocchio::Data data(model);
    const long count = std::atol(argv[3]), check = std::atol(argv[4]);
    const int nv = model.nv;
    std::vector<double> states(4 * count * nv);
    {
        std::ifstream in(argv[2], std::ios::binary);
        in.read(reinterpret_cast<char *>(states.data()), states.size() * sizeof(double));
        if (!in) {
            std::fprintf(stderr, "cannot read %ld states from %s\n", count, argv[2]);
            return 2;
        }
    }
    const auto tool = model.getFrameId(argv[6]);
    using Vector = Eigen::Map<const Eigen::VectorXd>;
    auto q = [&](long k) { return Vector(states.data() + k * nv, nv); };
    auto v = [&](long k) { return Vector(states.data() + (count + k) * nv, nv); };
    auto a = [&](long k) { return Vector(states.data() + (2 * count + k) * nv, nv); };
    auto tau = [&](long k) { return Vector(states.data() + (3 * count + k) * nv, nv); };
    pinocchio::Data::Matrix6x J(6, nv);

    std::ofstream out(argv[5], std::ios::binary);
    auto flat = [](const Eigen::MatrixXd &m) {
        Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> r = m;
        return std::vector<double>(r.data(), r.data() + r.size());
    };
    // One algorithm: its results on the first `check` states, and a pass over all of them.
    // The pass holds `run` (a lambda) by value and calls it directly: one indirect call per
    // pass, through std::function, none per state.
    struct Algorithm {
        std::string name;
        std::function<void()> pass;
    };
    std::vector<Algorithm> algorithms;
    auto add = [&](const char *name, auto run, auto result) {
        for (long k = 0; k < check; ++k) {
            run(k);
            const std::vector<double> values = result();
            out.write(reinterpret_cast<const char *>(values.data()), values.size() * sizeof(double));
        }
        algorithms.push_back({name, [run, count] {
                                  for (long k = 0; k < count; ++k) run(k);
                              }});
    };

    add("fkine",
        [&](long k) { pinocchio::forwardKinematics(model, data, q(k));
                      pinocchio::updateFramePlacement(model, data, tool); },
        [&] { return flat(data.oMf[tool].toHomogeneousMatrix()); });
    add("jacob0",
        [&](long k) { pinocchio::computeFrameJacobian(model, data, q(k), tool,
                                                      pinocchio::LOCAL_WORLD_ALIGNED, J); },
        [&] { return flat(J); });
    add("jacobe",
        [&](long k) { pinocchio::computeFrameJacobian(model, data, q(k), tool, pinocchio::LOCAL, J); },
        [&] { return flat(J); });
    add("inertia", [&](long k) { pinocchio::crba(model, data, q(k)); },
        [&] { Eigen::MatrixXd M = data.M;  // crba fills the upper triangle
              M.triangularView<Eigen::StrictlyLower>() = M.transpose();
              return flat(M); });
    add("coriolis", [&](long k) { pinocchio::computeCoriolisMatrix(model, data, q(k), v(k)); },
        [&] { return flat(data.C); });
    add("gravload", [&](long k) { pinocchio::computeGeneralizedGravity(model, data, q(k)); },
        [&] { return flat(data.g); });
    add("rne", [&](long k) { pinocchio::rnea(model, data, q(k), v(k), a(k)); },
        [&] { return flat(data.tau); });
    add("accel", [&](long k) { pinocchio::aba(model, data, q(k), v(k), tau(k)); },
        [&] { return flat(data.ddq); });
    out.close();
    std::printf("ready\n");
    std::fflush(stdout);

    std::string name;
    double budget;
    while (std::cin >> name >> budget) {
        const auto found = std::find_if(algorithms.begin(), algorithms.end(),
                                        [&](const Algorithm &a) { return a.name == name; });
        if (found == algorithms.end()) {
            std::fprintf(stderr, "unknown algorithm %s\n", name.c_str());
            return 2;
        }
        double best = 1e300;
        const auto start = Clock::now();
        for (auto end = start; std::chrono::duration<double>(end - start).count() < budget;) {
            const auto begin = Clock::now();
            found->pass();
            end = Clock::now();
            best = std::min(best, std::chrono::duration<double>(end - begin).count());
        }
        std::printf("%.6e\n", best / count);
        std::fflush(stdout);
    }
    return 0;
}
