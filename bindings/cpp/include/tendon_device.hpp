// tendon_device.hpp: C++17 RAII over the device library's C ABI
// (tendon_device.h). Header-only, no logic of its own: each member is one
// C call, a failure is thrown as tendon::Error with the library's code and
// message. Link as for C: `pkg-config --cflags --libs tendon_device`.
//
// A tendon::Device is used only on the thread that opened it (iceoryx2
// ports cannot move between threads): a call from another thread throws
// Error with code TENDON_E_WRONG_THREAD, and the destructor of a Device
// destroyed on another thread cannot close the link (it stays open until
// the process ends).
#ifndef TENDON_DEVICE_HPP
#define TENDON_DEVICE_HPP

#include <tendon_device.h>

#include <chrono>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

namespace tendon {

/// A failed call: the library's code and this thread's message.
class Error : public std::runtime_error {
public:
    Error(tendon_result code, const char *message)
        : std::runtime_error(message ? message : ""), code_(code) {}
    tendon_result code() const noexcept { return code_; }

private:
    tendon_result code_;
};

namespace detail {
inline void check(tendon_result r) {
    if (r != TENDON_OK) throw Error(r, tendon_last_error());
}

/// A library handle owned by one object: move-only, given back to the
/// library with `Close` (which takes NULL) on destruction.
template <typename T, tendon_result (*Close)(T *)>
class Owned {
public:
    Owned() = default;
    Owned(const Owned &) = delete;
    Owned &operator=(const Owned &) = delete;
    Owned(Owned &&other) noexcept : p_(std::exchange(other.p_, nullptr)) {}
    Owned &operator=(Owned &&other) noexcept {
        if (this != &other) {
            Close(p_);
            p_ = std::exchange(other.p_, nullptr);
        }
        return *this;
    }
    ~Owned() { Close(p_); }

    T *get() const noexcept { return p_; }
    /// Where the library's constructor writes the new handle.
    T **out() noexcept { return &p_; }
    /// The handle, no longer owned.
    T *release() noexcept { return std::exchange(p_, nullptr); }

private:
    T *p_ = nullptr;
};
}  // namespace detail

/// The defaults of device::LinkConfig, with struct_size and version set.
inline tendon_device_config default_config() {
    tendon_device_config c{};
    detail::check(tendon_device_config_default(&c));
    return c;
}

/// DEVICE.md's EMG chain (20 Hz, 6 Hz, 0.798 mV), with struct_size and version set.
inline tendon_emg_settings default_emg_settings() {
    tendon_emg_settings s{};
    detail::check(tendon_emg_settings_default(&s));
    return s;
}

/// One device link to a tendond instance; move-only, closed on destruction.
class Device {
public:
    /// Opens `instance` as node `node_name` (iceoryx2 root and prefix from
    /// TENDON_IOX2_ROOT / TENDON_IOX2_PREFIX).
    Device(const std::string &node_name, const std::string &instance) {
        detail::check(tendon_device_open(node_name.c_str(), instance.c_str(), nullptr, device_.out()));
    }
    Device(const std::string &node_name, const std::string &instance,
           const tendon_device_config &config) {
        detail::check(tendon_device_open(node_name.c_str(), instance.c_str(), &config, device_.out()));
    }

    /// Publishes `m` now (CLOCK_MONOTONIC); a bad field throws (TENDON_E_ARGUMENT).
    void publish(const tendon_measurement &m) { detail::check(tendon_device_publish(device_.get(), &m)); }

    /// Publishes `m` as the sample at `device_ns` on the device's own timeline.
    void publish_at(const tendon_measurement &m, std::uint64_t device_ns) {
        detail::check(tendon_device_publish_at(device_.get(), &m, device_ns));
    }

    /// True once the newest decision tick is answered, false when no answer
    /// came within `timeout` (or no tick is open).
    bool wait_command(std::chrono::milliseconds timeout) {
        const auto ms = timeout.count() < 0 ? 0 : timeout.count() > UINT32_MAX ? UINT32_MAX : timeout.count();
        const tendon_result r = tendon_device_wait_command(device_.get(), static_cast<std::uint32_t>(ms));
        if (r == TENDON_E_TIMEOUT) return false;
        detail::check(r);
        return true;
    }

    /// The force to apply now: held command, ramp to zero, or zero.
    double force_now() {
        double f = 0.0;
        detail::check(tendon_device_force_now(device_.get(), &f));
        return f;
    }

    /// The force at `device_ns` on the device's own timeline.
    double force_at(std::uint64_t device_ns) {
        double f = 0.0;
        detail::check(tendon_device_force_at(device_.get(), device_ns, &f));
        return f;
    }

    /// The oldest event not yet collected, if any.
    std::optional<tendon_event> next_event() {
        tendon_event e{};
        const tendon_result r = tendon_device_next_event(device_.get(), &e);
        if (r == TENDON_E_EMPTY) return std::nullopt;
        detail::check(r);
        return e;
    }

    tendon_counters counters() const {
        tendon_counters c{};
        detail::check(tendon_device_counters(device_.get(), &c));
        return c;
    }

    tendon_link_status status() const {
        tendon_link_status s{};
        detail::check(tendon_device_status(device_.get(), &s));
        return s;
    }

    /// Whether tendond (a command publisher and sample subscriber) is there.
    bool controller_present() const {
        bool present = false;
        detail::check(tendon_device_controller_present(device_.get(), &present));
        return present;
    }

    /// Closes now, reporting a failure (the destructor cannot).
    void close() {
        tendon_device *d = device_.release();
        detail::check(tendon_device_close(d));
    }

    /// The C handle, for a call this class does not wrap.
    tendon_device *get() noexcept { return device_.get(); }

private:
    detail::Owned<tendon_device, tendon_device_close> device_;
};

/// The EMG envelope of one channel (DEVICE.md's chain); move-only.
class EmgEnvelope {
public:
    explicit EmgEnvelope(double sample_rate_hz) {
        detail::check(tendon_emg_envelope_new(sample_rate_hz, nullptr, envelope_.out()));
    }
    EmgEnvelope(double sample_rate_hz, const tendon_emg_settings &settings) {
        detail::check(tendon_emg_envelope_new(sample_rate_hz, &settings, envelope_.out()));
    }

    /// The normalised envelope in [0, 1] after `raw_mv`; a raw sample that
    /// is not finite or beyond ±1e6 mV throws (state unchanged).
    double push(double raw_mv) {
        double e = 0.0;
        detail::check(tendon_emg_envelope_push(envelope_.get(), raw_mv, &e));
        return e;
    }

    /// Back to the zero state.
    void reset() { detail::check(tendon_emg_envelope_reset(envelope_.get())); }

private:
    detail::Owned<tendon_emg_envelope, tendon_emg_envelope_free> envelope_;
};

}  // namespace tendon

#endif  // TENDON_DEVICE_HPP
