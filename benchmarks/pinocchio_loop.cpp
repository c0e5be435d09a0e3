// Pinocchio at its best, as a compiled loop: the batch yardstick of benchmarks/bench.py.
//
// Reads a Pinocchio model saved by its Python bindings (Model.saveToText) and N states
// (q, v, a, tau: float64, row-major (N, nv) each, one after the other), runs each algorithm
// over the N states in a plain C++ loop, and prints one line per algorithm:
//   <name> <best seconds per state over the repeats>
// It also writes the results of the first CHECK states of every algorithm (float64, in the
// order of the lines) to the check file, for the agreement test that runs before any timing.
//
// Built by benchmarks/pinocchio_cpp.py with -O3 -march=native against the headers of the `pin`
// wheel and Eigen from `cmeel-eigen`:
//   pinocchio_loop MODEL.txt STATES.bin N REPEATS CHECK CHECK_OUT.bin TOOL_FRAME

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
#include <string>
#include <vector>

using Clock = std::chrono::steady_clock;

int main(int argc, char **argv) {
    if (argc != 8) {
        std::fprintf(stderr, "usage: %s MODEL STATES N REPEATS CHECK CHECK_OUT TOOL_FRAME\n", argv[0]);
        return 2;
    }
    pinocchio::Model model;
    model.loadFromText(argv[1]);
    pinocchio::Data data(model);
    const long count = std::atol(argv[3]), repeats = std::atol(argv[4]), check = std::atol(argv[5]);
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
    const auto tool = model.getFrameId(argv[7]);
    using Vector = Eigen::Map<const Eigen::VectorXd>;
    auto q = [&](long k) { return Vector(states.data() + k * nv, nv); };
    auto v = [&](long k) { return Vector(states.data() + (count + k) * nv, nv); };
    auto a = [&](long k) { return Vector(states.data() + (2 * count + k) * nv, nv); };
    auto tau = [&](long k) { return Vector(states.data() + (3 * count + k) * nv, nv); };
    pinocchio::Data::Matrix6x J(6, nv);

    std::ofstream out(argv[6], std::ios::binary);
    auto flat = [](const Eigen::MatrixXd &m) {
        Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> r = m;
        return std::vector<double>(r.data(), r.data() + r.size());
    };
    // One algorithm: its results on the first `check` states, then the best time per state of
    // the loop over all of them. `run` and `result` are template arguments, so the timed loop
    // calls the algorithm directly (no indirect call per state).
    auto measure = [&](const char *name, auto run, auto result) {
        for (long k = 0; k < check; ++k) {
            run(k);
            const std::vector<double> values = result();
            out.write(reinterpret_cast<const char *>(values.data()), values.size() * sizeof(double));
        }
        double best = 1e300;
        for (long r = 0; r < repeats; ++r) {
            const auto start = Clock::now();
            for (long k = 0; k < count; ++k) run(k);
            const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
            best = std::min(best, seconds / count);
        }
        std::printf("%s %.6e\n", name, best);
    };

    measure("fkine",
            [&](long k) { pinocchio::forwardKinematics(model, data, q(k));
                          pinocchio::updateFramePlacement(model, data, tool); },
            [&] { return flat(data.oMf[tool].toHomogeneousMatrix()); });
    measure("jacob0",
            [&](long k) { pinocchio::computeFrameJacobian(model, data, q(k), tool,
                                                          pinocchio::LOCAL_WORLD_ALIGNED, J); },
            [&] { return flat(J); });
    measure("jacobe",
            [&](long k) { pinocchio::computeFrameJacobian(model, data, q(k), tool, pinocchio::LOCAL, J); },
            [&] { return flat(J); });
    measure("inertia", [&](long k) { pinocchio::crba(model, data, q(k)); },
            [&] { Eigen::MatrixXd M = data.M;  // crba fills the upper triangle
                  M.triangularView<Eigen::StrictlyLower>() = M.transpose();
                  return flat(M); });
    measure("coriolis", [&](long k) { pinocchio::computeCoriolisMatrix(model, data, q(k), v(k)); },
            [&] { return flat(data.C); });
    measure("gravload", [&](long k) { pinocchio::computeGeneralizedGravity(model, data, q(k)); },
            [&] { return flat(data.g); });
    measure("rne", [&](long k) { pinocchio::rnea(model, data, q(k), v(k), a(k)); },
            [&] { return flat(data.tau); });
    measure("accel", [&](long k) { pinocchio::aba(model, data, q(k), v(k), tau(k)); },
            [&] { return flat(data.ddq); });
    return 0;
}
