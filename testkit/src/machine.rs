//! The machine a measurement ran on, for the headers of reports.

/// Cores, CPU model and kernel, as Linux reports them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Machine {
    pub logical_cpus: usize,
    /// The first `model name` of /proc/cpuinfo.
    pub cpu_model: Option<String>,
    /// /proc/sys/kernel/osrelease.
    pub kernel: Option<String>,
}

impl Machine {
    /// Reads the machine once; what cannot be read stays `None` (0 CPUs).
    pub fn read() -> Self {
        let cpu_model = std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_owned())
        });
        let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease")
            .ok()
            .map(|s| s.trim().to_owned());
        Self {
            logical_cpus: std::thread::available_parallelism().map_or(0, |n| n.get()),
            cpu_model,
            kernel,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_machine_has_a_cpu_and_a_kernel() {
        let m = Machine::read();
        assert!(m.logical_cpus > 0);
        assert!(m.kernel.is_some_and(|k| !k.is_empty()));
    }
}
