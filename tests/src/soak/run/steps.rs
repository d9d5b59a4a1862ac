//! The soak's main loop: faults at their times, restarts, plant runs judged
//! as they end, and the final stop and leftover check.

use super::*;

const POLL: Duration = Duration::from_millis(20);

impl Soak<'_> {
    pub(super) fn run(&mut self) {
        let start = Instant::now();
        let end = start + Duration::from_secs_f64(self.settings.duration_s);
        self.start_tendond(false);
        self.start_plant(self.settings.duration_s);
        let mut next_fault = start + Duration::from_secs_f64(self.rng.uniform(3.0, 6.0));
        let mut next_rss = start;
        while Instant::now() < end {
            let now = Instant::now();
            self.resume_stalled(now);
            if self.tendond_restart_at.is_some_and(|t| now >= t) {
                self.tendond_restart_at = None;
                self.start_tendond(true);
            }
            if self.plant_restart_at.is_some_and(|t| now >= t) {
                self.plant_restart_at = None;
                *self.report.restarts.entry("plant".into()).or_default() += 1;
                self.start_plant((end - now).as_secs_f64());
            }
            self.watch_children(end);
            if now >= next_fault {
                self.inject();
                next_fault = now + Duration::from_secs_f64(self.rng.uniform(2.0, 5.0));
            }
            if now >= next_rss {
                next_rss = now + Duration::from_secs(1);
                self.sample_rss();
            }
            std::thread::sleep(POLL);
        }
    }

    fn sample_rss(&mut self) {
        if let Some(pid) = self.tendond.as_ref().and_then(Supervised::pid) {
            self.rss.sample("tendond", pid, RSS_WARM_UP);
        }
        if let Some(pid) = self.plant.as_ref().and_then(|p| p.child.pid()) {
            self.rss.sample("plant-sim", pid, RSS_WARM_UP);
        }
    }

    fn resume_stalled(&mut self, now: Instant) {
        let due: Vec<_> = self
            .stopped
            .iter()
            .filter(|(t, _)| now >= *t)
            .map(|(_, w)| *w)
            .collect();
        self.stopped.retain(|(t, _)| now < *t);
        for who in due {
            self.signal(who, libc::SIGCONT);
        }
    }

    fn signal(&self, who: &str, sig: i32) {
        let child = match who {
            "tendond" => self.tendond.as_ref(),
            _ => self.plant.as_ref().map(|p| &p.child),
        };
        if let Some(c) = child {
            let _ = c.signal(sig);
        }
    }

    fn is_stopped(&self, who: &str) -> bool {
        self.stopped.iter().any(|(_, w)| *w == who)
    }

    /// One fault of a random kind whose target is up (none if neither is).
    fn inject(&mut self) {
        let kinds: Vec<ProcessFault> = ProcessFault::ALL
            .into_iter()
            .filter(|k| match k {
                ProcessFault::KillTendond | ProcessFault::StallTendond => {
                    self.tendond.is_some() && !self.is_stopped("tendond")
                }
                _ => self.plant.is_some() && !self.is_stopped("plant"),
            })
            .collect();
        if kinds.is_empty() {
            return;
        }
        let kind = kinds[self.rng.below(kinds.len())];
        let now = Instant::now();
        match kind {
            ProcessFault::KillTendond => {
                if let Some(mut t) = self.tendond.take() {
                    t.kill();
                }
                let delay = self.rng.uniform(0.3, 1.5);
                self.tendond_restart_at = Some(now + Duration::from_secs_f64(delay));
            }
            ProcessFault::KillPlant => {
                if let Some(mut p) = self.plant.take() {
                    p.child.kill();
                    self.count_bad_samples(&p, p.started.elapsed().as_secs_f64());
                }
                let delay = self.rng.uniform(0.3, 1.0);
                self.plant_restart_at = Some(now + Duration::from_secs_f64(delay));
            }
            ProcessFault::StallTendond | ProcessFault::StallPlant => {
                let who = if kind == ProcessFault::StallTendond {
                    "tendond"
                } else {
                    "plant"
                };
                let stall = Duration::from_secs_f64(self.rng.uniform(0.08, 0.4));
                self.signal(who, libc::SIGSTOP);
                self.stopped.push((now + stall, who));
            }
        }
        self.count(kind.name());
    }

    /// The bad samples a plant run had published by `age_s`.
    fn count_bad_samples(&mut self, p: &PlantRun, age_s: f64) {
        let published: Vec<String> = p
            .bad_samples
            .iter()
            .filter(|(_, seq)| (*seq as f64) / SAMPLE_HZ < age_s)
            .map(|(k, _)| format!("sample_{}", k.replace('-', "_")))
            .collect();
        for k in published {
            self.count(&k);
        }
    }

    fn watch_children(&mut self, end: Instant) {
        if let Some(t) = self.tendond.as_mut()
            && let Some(st) = t.try_status()
        {
            let name = t.name().to_owned();
            self.tendond = None;
            self.violation(format!("{name} exited by itself: {st}"));
            self.tendond_restart_at = Some(Instant::now() + Duration::from_secs(1));
        }
        let ended = self.plant.as_mut().and_then(|p| p.child.try_status());
        if let Some(st) = ended {
            let p = self.plant.take().expect("checked above");
            self.plant_ended(&p, st.success());
            let left = end.saturating_duration_since(Instant::now()).as_secs_f64();
            if st.success() && left > 3.0 {
                self.start_plant(left);
            } else if left > 3.0 {
                // A failed start is reported once per second at most, not in a burst.
                self.plant_restart_at = Some(Instant::now() + Duration::from_secs(1));
            }
        }
    }

    fn plant_ended(&mut self, p: &PlantRun, success: bool) {
        if !success {
            self.violation(format!("{} failed (see {}.log)", p.name, p.name));
            return;
        }
        self.count_bad_samples(p, f64::INFINITY);
        let summary: Option<RunSummary> = std::fs::read_to_string(&p.summary)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        let Some(summary) = summary else {
            self.violation(format!("{}: no readable summary", p.name));
            return;
        };
        let up = self.tendond.is_some()
            && !self.is_stopped("tendond")
            && self.tendond_up_since.elapsed() >= SERVE_AGAIN_WITHIN;
        let v: Verdict = judge::judge(&p.name, &summary, up);
        self.report.plant_runs_judged += 1;
        self.report.controller_loss_episodes += v.episodes;
        self.report.loss_to_zero_excused_host_stall += v.excused_host_stall;
        self.loss_ms.extend(v.loss_to_zero_ms);
        self.report.invariant_violations.extend(v.violations);
    }

    /// Stops both, judges the last plant run, checks what is left.
    pub(super) fn finish(&mut self) {
        for (_, who) in std::mem::take(&mut self.stopped) {
            self.signal(who, libc::SIGCONT);
        }
        if let Some(mut p) = self.plant.take() {
            let st = p.child.stop(Duration::from_secs(10));
            self.plant_ended(&p, st.is_some_and(|s| s.success()));
        }
        if let Some(mut t) = self.tendond.take() {
            match t.stop(Duration::from_secs(10)) {
                Some(st) if st.success() => {}
                other => self.violation(format!("tendond did not stop cleanly: {other:?}")),
            }
        }
        self.loss_ms.sort_by(f64::total_cmp);
        self.report.max_controller_loss_to_zero_ms = self.loss_ms.last().copied().unwrap_or(0.0);
        self.report.median_controller_loss_to_zero_ms = self
            .loss_ms
            .get(self.loss_ms.len() / 2)
            .copied()
            .unwrap_or(0.0);
        self.report.rss_growth_kb = self
            .rss
            .growth_kb()
            .into_iter()
            .map(|(k, v)| (k.to_owned(), v))
            .collect();
        for (who, kb) in self.report.rss_growth_kb.clone() {
            if kb > RSS_GROWTH_LIMIT_KB {
                self.violation(format!("{who}: resident memory grew {kb} kB after warm-up"));
            }
        }
        self.check_leftovers();
        self.sandbox.clean();
    }

    /// What the processes left: nothing in the root, only iceoryx2's one
    /// marker file per prefix in /dev/shm (by design).
    fn check_leftovers(&mut self) {
        let mut left: Vec<String> = self
            .sandbox
            .root_files()
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        left.extend(
            self.sandbox
                .shm_files()
                .into_iter()
                .filter(|f| !f.ends_with("global_mgmt"))
                .map(|f| format!("/dev/shm/{f}")),
        );
        if !left.is_empty() {
            self.violation(format!(
                "{} files left in the iceoryx2 root and /dev/shm",
                left.len()
            ));
        }
        self.report.leftover_files = left;
    }
}
