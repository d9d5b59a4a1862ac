#!/usr/bin/env python3
"""The NMPC problems recorded by `tendon-peer export`, solved with CasADi + IPOPT.

The NLP is the one our NMPC solves (control/src/nmpc): the force-form model
x = [F_T, L_MT, dL_MT/dt] with the activation given, Hermite-Simpson direct
collocation in compressed form with M intervals per ZOH period, the actuator
force held over each ZOH interval and boxed, the tendon-force bound at every
collocation point and every midpoint with one shared slack sigma >= 0
penalised linearly, and the cost of eq. (8). Same scaling of the variables as
ours (F0, L_opt, V_max). The model below is a line-by-line copy of
model/src/curves.rs, musculotendon.rs and force_form.rs, with the same
branches as casadi.if_else; it is checked against the Rust model's values
exported with every instance before anything is solved.

Two runs per instance, IPOPT's default tolerances, expand=True:
  ipopt     its own initial guess: no assistance, states from the unassisted rollout;
  ipopt_ws  our initial guess: our warm start (the shifted previous plan), states
            from the rollout under it.

Usage: ipopt_nmpc.py INSTANCES.json OUT.json [--repetitions R]
"""

import argparse
import json
import os
import platform
import statistics
import sys
import time

import casadi as ca

FORMAT_VERSION = 1


def force_form_model(mc):
    """f(x, a, F_ac) of the force form, as a CasADi SX function."""
    f0 = mc["max_isometric_force_n"]
    l_opt = mc["optimal_fiber_length_m"]
    l_ts = mc["tendon_slack_length_m"]
    width = mc["fiber_width_m"]
    min_fiber = mc["min_fiber_length_m"]
    v_max = mc["max_velocity_mps"]
    damping = mc["damping"]
    k1, k2 = mc["fv_slope"], mc["fv_offset"]
    pe_exponent, pe_per_scale = mc["passive_exponent_per_length"], mc["passive_per_scale"]
    a_t, k_t = mc["tendon_toe_scale"], mc["tendon_toe_exponent"]
    e_toe, f_toe, k_lin = (
        mc["tendon_toe_strain"],
        mc["tendon_toe_force"],
        mc["tendon_linear_stiffness"],
    )
    r, m, g = mc["lever_ratio"], mc["mass_kg"], mc["gravity_mps2"]
    (b1_1, b2_1, b3_1, b4_1), (b1_2, b2_2, b3_2, b4_2), (b1_3, b2_3, b3_3, _) = mc[
        "active_force_length_terms"
    ]
    third_exponent = -0.5 / (b3_3 * b3_3)
    # Derived constants, computed as musculotendon.rs's `Derived` does.
    per_l_opt = 1.0 / l_opt
    velocity_per_force = v_max / f0
    acceleration_per_force = -r * r / m
    gravity_on_lever = g * r

    def exp_minus_one(x):  # curves.rs exp_minus_one
        return ca.if_else(ca.fabs(x) > 1e-2, ca.exp(x) - 1.0, ca.expm1(x))

    def active_force_length(l):  # curves.rs active_force_length
        o1, o2, o3 = l - b2_1, l - b2_2, l - b2_3
        w1, w2 = l * b4_1 + b3_1, l * b4_2 + b3_2
        w1_sq, w2_sq = w1 * w1, w2 * w2
        product = w1_sq * w2_sq
        big = product > 1e-30
        inverse = 1.0 / product
        q1 = ca.if_else(big, o1 * o1 * w2_sq * inverse, o1 * o1 / w1_sq)
        q2 = ca.if_else(big, o2 * o2 * w1_sq * inverse, o2 * o2 / w2_sq)
        return (
            ca.exp(q1 * -0.5) * b1_1
            + ca.exp(q2 * -0.5) * b1_2
            + ca.exp(o3 * o3 * third_exponent) * b1_3
        )

    def passive_force(l):  # curves.rs PassiveCurve::force
        return ca.if_else(l > 1.0, exp_minus_one((l - 1.0) * pe_exponent) * pe_per_scale, 0.0)

    def tendon_strain(force):  # curves.rs TendonCurve::strain (normalised force)
        return ca.if_else(
            force <= 0.0,
            force * (1.0 / (a_t * k_t)),
            ca.if_else(
                force < f_toe,
                # fmax only keeps the untaken branch finite; if_else discards it anyway.
                ca.log1p(ca.fmax(force, 0.0) * (1.0 / a_t)) * (1.0 / k_t),
                (force - f_toe) * (1.0 / k_lin) + e_toe,
            ),
        )

    def tendon_stiffness(strain):  # curves.rs TendonCurve::stiffness
        return ca.if_else(
            strain <= 0.0,
            a_t * k_t,
            ca.if_else(strain < e_toe, ca.exp(strain * k_t) * (a_t * k_t), k_lin),
        )

    def fiber_from_tendon_force(force_n, mtu_length):  # force_form.rs
        strain = tendon_strain(force_n * (1.0 / f0))
        tendon_length = (strain + 1.0) * l_ts
        projected = mtu_length - tendon_length
        fiber = ca.sqrt(projected * projected + width * width)
        return fiber, projected / fiber

    def fiber_velocity(activation, fiber, cos_pennation, force_n):  # musculotendon.rs
        projected = cos_pennation * fiber
        l = fiber * per_l_opt
        f_l, f_pe = active_force_length(l), passive_force(l)
        numerator = force_n * fiber - projected * (f_pe + activation * f_l * k2) * f0
        denominator = projected * (activation * f_l * k1 + damping)
        velocity = numerator * (1.0 / denominator * velocity_per_force)
        return ca.if_else(ca.logic_and(fiber <= min_fiber, velocity < 0.0), 0.0, velocity)

    x = ca.SX.sym("x", 3)
    activation = ca.SX.sym("a")
    actuator_n = ca.SX.sym("F_ac")
    force_n, mtu_length, mtu_velocity = x[0], x[1], x[2]
    fiber, cos_pennation = fiber_from_tendon_force(force_n, mtu_length)
    v_fiber = fiber_velocity(activation, fiber, cos_pennation, force_n)
    strain = tendon_strain(force_n * (1.0 / f0))
    stiffness = tendon_stiffness(strain) * (f0 / l_ts)
    rate = ca.vertcat(
        stiffness * (mtu_velocity - v_fiber / cos_pennation),
        mtu_velocity,
        (force_n + actuator_n) * acceleration_per_force + gravity_on_lever,
    )
    return ca.Function("f", [x, activation, actuator_n], [rate])


def check_model(f, instances):
    """Largest relative difference between the symbolic model and the Rust values."""
    worst = 0.0
    for inst in instances:
        for c in inst["model_check"]:
            ours = f(c["x"], c["activation"], c["actuator_force_n"]).full().ravel()
            for got, want in zip(ours, c["rate"]):
                worst = max(worst, abs(got - want) / max(abs(want), 1e-12))
    return worst


class HorizonNlp:
    """The collocation NLP of one horizon length N, built once and solved per instance."""

    def __init__(self, f, mc, ocp, steps, options):
        m = ocp["collocation_per_zoh"]
        k = steps * m
        h = ocp["interval_s"]
        f0 = mc["max_isometric_force_n"]
        scale = ca.DM([f0, mc["optimal_fiber_length_m"], mc["max_velocity_mps"]])
        self.steps, self.k, self.f0, self.scale = steps, k, f0, scale

        xi = ca.MX.sym("xi", 3, k)  # scaled states at points 1..K
        u = ca.MX.sym("u", steps)  # F_ac / F0
        sigma = ca.MX.sym("sigma")  # slack, in F0
        x0 = ca.MX.sym("x0", 3)
        a_nodes = ca.MX.sym("a_nodes", k + 1)
        a_mid = ca.MX.sym("a_mid", k)
        desired = ca.MX.sym("desired", k + 1)
        applied = ca.MX.sym("applied")

        states = [x0] + [scale * xi[:, i] for i in range(k)]
        defects, bounds = [], []
        for i in range(k):
            force = u[i // m] * f0
            f_left = f(states[i], a_nodes[i], force)
            f_right = f(states[i + 1], a_nodes[i + 1], force)
            x_mid = 0.5 * (states[i] + states[i + 1]) + h / 8.0 * (f_left - f_right)
            f_mid = f(x_mid, a_mid[i], force)
            defects.append(
                (states[i + 1] - states[i] - h / 6.0 * (f_left + 4.0 * f_mid + f_right)) / scale
            )
            bounds.append(xi[0, i] - sigma)  # point i + 1
            bounds.append(x_mid[0] / f0 - sigma)  # midpoint i + 1/2
        w1, w2, w3 = ocp["w_actuator"], ocp["w_actuator_rate"], ocp["w_tracking"]
        cost = 0
        previous = applied / f0
        for j in range(steps):
            cost += w1 * u[j] ** 2 + w2 * (u[j] - previous) ** 2
            previous = u[j]
        for i in range(1, k + 1):
            cost += w3 / m * (xi[0, i - 1] - desired[i] / f0) ** 2
        cost += ocp["slack_penalty_per_n"] * f0 * sigma

        decision = ca.vertcat(ca.vec(xi), u, sigma)
        params = ca.vertcat(x0, a_nodes, a_mid, desired, applied)
        g = ca.vertcat(*defects, *bounds)
        self.solver = ca.nlpsol(
            f"nmpc_N{steps}", "ipopt", {"x": decision, "p": params, "f": cost, "g": g}, options
        )
        n_defects, n_bounds = 3 * k, 2 * k
        inf = float("inf")
        self.lbg = [0.0] * n_defects + [-inf] * n_bounds
        self.ubg = [0.0] * n_defects + [ocp["threshold_n"] / f0] * n_bounds
        self.lbx = [-inf] * (3 * k) + [ocp["actuator_min_n"] / f0] * steps + [0.0]
        self.ubx = [inf] * (3 * k) + [ocp["actuator_max_n"] / f0] * steps + [inf]

    def solve(self, inst, guess_controls, guess_states, repetitions):
        scale = self.scale.full().ravel()
        xi0 = []
        for state in guess_states[1:]:  # column-major vec of the 3 x K matrix
            xi0.extend(state[c] / scale[c] for c in range(3))
        x_init = xi0 + [c / self.f0 for c in guess_controls] + [0.0]
        p = (
            list(inst["x0"])
            + inst["activation_nodes"]
            + inst["activation_midpoints"]
            + inst["desired_n"]
            + [inst["applied_force_n"]]
        )
        calls, walls, procs, functions = [], [], [], []
        for _ in range(repetitions):
            started = time.perf_counter()
            sol = self.solver(
                x0=x_init, p=p, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg
            )
            calls.append(time.perf_counter() - started)
            stats = self.solver.stats()
            walls.append(stats["t_wall_total"])
            procs.append(stats["t_proc_total"])
            # CasADi's own share: evaluations of f, g, their derivatives and the Hessian.
            functions.append(
                sum(v for key, v in stats.items() if key.startswith("t_wall_nlp_"))
            )
        z = sol["x"].full().ravel()
        controls = [v * self.f0 for v in z[3 * self.k : 3 * self.k + self.steps]]
        return {
            "id": inst["id"],
            "success": bool(stats["success"]),
            "return_status": str(stats["return_status"]),
            "controls_n": controls,
            "objective": float(sol["f"]),
            "slack_n": float(z[-1]) * self.f0,
            "iterations": int(stats["iter_count"]),
            "t_call_s": statistics.median(calls),
            "t_wall_total_s": statistics.median(walls),
            "t_proc_total_s": statistics.median(procs),
            "t_wall_functions_s": statistics.median(functions),
            "repetitions": repetitions,
        }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("instances")
    parser.add_argument("out")
    parser.add_argument("--repetitions", type=int, default=3)
    args = parser.parse_args()

    with open(args.instances) as fh:
        data = json.load(fh)
    if data["format_version"] != FORMAT_VERSION:
        sys.exit(f"instances format {data['format_version']}, this script reads {FORMAT_VERSION}")
    mc, ocp, instances = data["model"], data["ocp"], data["instances"]

    f = force_form_model(mc)
    worst = check_model(f, instances)
    print(f"symbolic model vs Rust model: largest relative difference {worst:.2e}")
    if not worst < 1e-9:
        sys.exit("the symbolic model does not match the Rust model")

    # IPOPT's defaults (tol 1e-8, MUMPS, exact Hessian); only its printing is off.
    options = {"expand": True, "print_time": False, "record_time": True, "ipopt.print_level": 0, "ipopt.sb": "yes"}
    nlps = {}
    runs = {"ipopt": [], "ipopt_ws": []}
    for n, inst in enumerate(instances):
        steps = inst["steps"]
        if steps not in nlps:
            nlps[steps] = HorizonNlp(f, mc, ocp, steps, options)
        nlp = nlps[steps]
        runs["ipopt"].append(
            nlp.solve(inst, [0.0] * steps, inst["unassisted_states"], args.repetitions)
        )
        runs["ipopt_ws"].append(
            nlp.solve(inst, inst["warm_start_n"], inst["warm_start_states"], args.repetitions)
        )
        if (n + 1) % 50 == 0:
            print(f"solved {n + 1} of {len(instances)}", flush=True)

    with open("/proc/loadavg") as fh:
        load = fh.read().strip()
    out = {
        "casadi_version": ca.__version__,
        "python_version": platform.python_version(),
        "options": options,
        "model_check_max_rel_error": worst,
        "load_average": load,
        "runs": runs,
    }
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as fh:
        json.dump(out, fh)
    failed = {k: sum(not s["success"] for s in v) for k, v in runs.items()}
    print(f"solved {len(instances)} instances twice; IPOPT failures {failed}; wrote {args.out}")


if __name__ == "__main__":
    main()
