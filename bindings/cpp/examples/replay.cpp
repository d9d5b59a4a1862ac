// replay.cpp: a C++ driver that replays a 1 kHz recording through a running
// tendond in lockstep, on the device's own timeline, and writes what tendond
// commanded at every decision tick (as `tendon-replay --out` does).
//
//   replay_cpp INSTANCE RECORDING.csv [OUT.csv]
//
// Build (bindings/c/install.sh puts tendon_device.hpp beside tendon_device.h):
//   c++ -std=c++17 -Wall -Wextra -Werror replay.cpp $(pkg-config --cflags --libs tendon_device) -o replay_cpp
#include <tendon_device.hpp>

#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

std::vector<std::string> split(const std::string &line) {
    std::vector<std::string> fields;
    std::istringstream s(line);
    for (std::string f; std::getline(s, f, ',');) {
        const auto first = f.find_first_not_of(" \t\r");
        const auto last = f.find_last_not_of(" \t\r");
        fields.push_back(first == std::string::npos ? "" : f.substr(first, last - first + 1));
    }
    if (!line.empty() && line.back() == ',') fields.emplace_back();
    return fields;
}

double number(const std::string &field) {
    char *end = nullptr;
    const double v = std::strtod(field.c_str(), &end);
    if (field.empty() || *end != '\0' || !std::isfinite(v))
        throw std::runtime_error("`" + field + "` is not a finite number");
    return v;
}

// Where each quantity sits in a line of the recording.
struct Columns {
    std::size_t count = 0, t_s = 0, excitation = 0, tendon_force_n = 0, mtu_length_m = 0,
                mtu_velocity_mps = 0, applied_n = 0;
    std::optional<std::size_t> activation;

    explicit Columns(const std::string &header) {
        const auto names = split(header);
        count = names.size();
        auto find = [&](const char *n) -> std::optional<std::size_t> {
            for (std::size_t i = 0; i < names.size(); ++i)
                if (names[i] == n) return i;
            return std::nullopt;
        };
        auto need = [&](const char *n, const char *instead = nullptr) {
            if (auto i = find(n)) return *i;
            if (instead)
                if (auto i = find(instead)) return *i;
            throw std::runtime_error(std::string("the recording has no column `") + n + "`");
        };
        t_s = need("t_s");
        excitation = need("measured_excitation", "excitation");
        activation = find("activation");
        tendon_force_n = need("tendon_force_n");
        mtu_length_m = need("mtu_length_m");
        mtu_velocity_mps = need("mtu_velocity_mps");
        applied_n = need("applied_actuator_force_n", "actuator_force_n");
    }

    // Row n of the recording as the sample at n milliseconds.
    tendon_measurement measurement(const std::string &line, std::uint64_t n) const {
        const auto f = split(line);
        if (f.size() != count) throw std::runtime_error("a row has another field count than the header");
        tendon_measurement m{};
        m.time_s = static_cast<double>(n) * 0.001;  // the device's sample clock
        m.tendon_force_n = number(f[tendon_force_n]);
        m.mtu_length_m = number(f[mtu_length_m]);
        m.mtu_velocity_mps = number(f[mtu_velocity_mps]);
        m.excitation = number(f[excitation]);
        m.activation = activation ? number(f[*activation]) : m.excitation;
        m.applied_actuator_force_n = number(f[applied_n]);
        return m;
    }
};

std::string shortest(double v) {
    char buffer[32];
    const auto r = std::to_chars(buffer, buffer + sizeof buffer, v);
    return std::string(buffer, r.ptr);
}

void replay(tendon::Device &device, std::istream &in, std::ostream &out) {
    const tendon_device_config config = tendon::default_config();
    std::string line;
    if (!std::getline(in, line)) throw std::runtime_error("the recording is empty");
    const Columns columns(line);
    out << "tick,actuator_force_n\n";
    for (std::uint64_t n = 0; std::getline(in, line); ++n) {
        const std::uint64_t device_ns = n * config.sample_period_ns;
        device.publish_at(columns.measurement(line, n), device_ns);
        while (auto event = device.next_event())
            std::cerr << "replay_cpp: event " << static_cast<int>(event->kind) << " at sample " << n << "\n";
        if (n % config.samples_per_tick != 0) continue;
        out << n / config.samples_per_tick << ',';
        if (device.wait_command(std::chrono::milliseconds(500))) out << shortest(device.force_at(device_ns));
        out << '\n';
    }
}

}  // namespace

int main(int argc, char **argv) {
    if (argc < 3 || argc > 4) {
        std::cerr << "usage: replay_cpp INSTANCE RECORDING.csv [OUT.csv]\n";
        return 2;
    }
    std::ifstream in(argv[2]);
    if (!in) {
        std::cerr << "replay_cpp: cannot read " << argv[2] << "\n";
        return 2;
    }
    std::ofstream file;
    if (argc == 4) file.open(argv[3]);
    std::ostream &out = argc == 4 ? file : std::cout;
    try {
        // A replay drives no actuator: without the slew limit, force_at
        // gives tendond's command as it came, which tendon-replay writes too.
        tendon_device_config config = tendon::default_config();
        config.slew_limit_n_per_s = std::numeric_limits<double>::infinity();
        tendon::Device device("replay-cpp", argv[1], config);
        // Wait up to 20 s for tendond, so that no sample goes unseen.
        for (int i = 0; !device.controller_present(); ++i) {
            if (i == 1000) throw std::runtime_error("no tendond on the instance after 20 s");
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
        replay(device, in, out);
        device.close();
    } catch (const std::exception &e) {
        std::cerr << "replay_cpp: " << e.what() << "\n";
        return 1;
    }
    out.flush();
    return out ? 0 : 1;
}
