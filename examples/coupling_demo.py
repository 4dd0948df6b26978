"""Force coupling (SPEC 2.3): the isolator on a 50 kg base, coupled to a moving ground.

The system: a ground that moves up with a crash pulse (velocity half-sine of 1 m/s over
100 ms), a stiff mount (k = 2e6 N/m, c = 8000 N.s/m: damping ratio 0.4 on the base), the
base mass m_base = 50 kg, and the isolator with its body: the FMU's defaults, the paper's
2000 J impact, so that the body lands on the base as the pulse arrives. The FMU carries the base mass (m_base > 0) and takes the
mount's force F_ext; the master computes F_ext from the FMU's x_base and v_base. No
output the master reads depends directly on F_ext, so this explicit loop is stable,
although the body (142.85 kg) is heavier than the base: with acceleration coupling
(a_base in, F_base out) the same loop blows up while the body sticks.

Four solutions, all at 1 ms communication steps where there is a master:
- fmpy: an explicit master loop over fmpy's FMU2Slave (set F_ext, doStep, get x_base, v_base);
- libcosim (libcosimpy): the same loop, libcosim stepping the FMU, F_ext set by an override;
- "held-force exact": the same held-force coupling solved with scipy (DOP853, rtol 1e-12)
  instead of the FMU: isolates the FMU's own error;
- "monolithic": the two-mass system with the mount and the ground solved as one ODE by
  scipy, no coupling at all: the physical answer.

The held force costs the coupling its own error (8e-4 m in x at c = 8000 over 0.4 s; with
c = 2000 it is 4e-3 m, and it grows over longer runs as the stick-slip timing drifts): a
smaller step, or a force the master extrapolates, reduces it. The FMU adds less than
1e-10 m to it.

Run: python examples/coupling_demo.py
Writes target/report/coupling_demo.{md,csv} and coupling_demo.png.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from qzs import fmu as H

NAME = "coupling_demo"
M_BASE = 50.0  # kg
MOUNT_K = 2e6  # N/m
MOUNT_C = 8000.0  # N.s/m
GROUND_V = 1.0  # m/s, peak of the ground's upward velocity
GROUND_T = 0.1  # s, duration of the pulse
STEP = 1e-3  # s, communication step
STOP = 0.4  # s
START_VALUES = dict(m_base=M_BASE)


def ground(t):
    """Ground position and velocity (+ down): it moves up by 2 V T / pi and stays."""
    w = math.pi / GROUND_T
    if t < GROUND_T:
        return -GROUND_V / w * (1.0 - math.cos(w * t)), -GROUND_V * math.sin(w * t)
    return -2.0 * GROUND_V / w, 0.0


def mount_force(p, t, x_base, v_base, c=MOUNT_C):
    """Force of the mount on the base (+ down): preloaded with the weight of body and
    base, so that x_base = 0 is the rest position before the pulse."""
    x_g, v_g = ground(t)
    return -(p["m"] + p["m_base"]) * p["g"] - MOUNT_K * (x_base - x_g) - c * (v_base - v_g)


def parameters():
    return H.full_parameters(dict(START_VALUES, m_base=M_BASE))


# --- the two-mass model in scipy (independent of the FMU) -------------------------------

class TwoMass:
    """Base (x_b, v_b) and body (y, w) in absolute coordinates (+ down), each by its own
    Newton law (SPEC 2.3): m_base x_b'' = m_base g + F_ext + F_base, m y'' = m g - F_base,
    F_base = R(x) + friction + c_v v with x = y - x_b. Stuck, both move with
    g + F_ext / (m + m_base); the body breaks away when m (g - a) - R(x) exceeds f(x)."""

    def __init__(self, p):
        self.p = p
        self.m, self.mb, self.g = p["m"], p["m_base"], p["g"]

    def level(self, x):
        return float(H.friction_level(x, self.p))

    def spring(self, x):
        return float(H.restoring_force(x, self.p))

    def held_force_needed(self, x, force):
        a = self.g + force / (self.m + self.mb)
        return self.m * (self.g - a) - self.spring(x)

    def at_rest(self, x, force):
        need = self.held_force_needed(x, force)
        if abs(need) <= self.level(x):
            return 0
        return 1 if need > 0 else -1

    def rhs(self, direction, force_fn):
        m, mb, g, cv = self.m, self.mb, self.g, self.p["c_v"]

        def f(t, u):
            xb, vb, y, w, _e = u
            force = force_fn(t, xb, vb)
            if direction == 0:
                a = g + force / (m + mb)
                return [vb, a, w, a, 0.0]
            x, v = y - xb, w - vb
            friction = direction * self.level(x)
            f_base = self.spring(x) + friction + cv * v
            return [vb, g + (force + f_base) / mb, w, g - f_base / m, (friction + cv * v) * v]
        return f

    def events(self, direction, force_fn):
        if direction == 0:
            def breakaway(t, u):
                x = u[2] - u[0]
                return self.level(x) - abs(self.held_force_needed(x, force_fn(t, u[0], u[1])))
            breakaway.terminal, breakaway.direction = True, -1.0
            return [breakaway]

        def stop(_t, u):
            return direction * (u[3] - u[1])
        stop.terminal, stop.direction = True, -1.0
        return [stop]

    def advance(self, t0, t1, u, direction, force_fn, rtol=1e-12, atol=1e-14):
        """From t0 to t1 with the force force_fn(t, x_b, v_b); returns (u, direction)."""
        t, u = t0, np.array(u, dtype=float)
        for _ in range(1000):
            if t >= t1:
                break
            sol = solve_ivp(self.rhs(direction, force_fn), (t, t1), u, method="DOP853",
                            rtol=rtol, atol=atol, events=self.events(direction, force_fn))
            if sol.status != 1:
                return sol.y[:, -1], direction
            t, u = sol.t_events[0][0], sol.y_events[0][0].copy()
            x = u[2] - u[0]
            force = force_fn(t, u[0], u[1])
            if direction == 0:
                direction = 1 if self.held_force_needed(x, force) > 0 else -1
            else:
                u[3] = u[1]  # stopped: the body moves with the base
                direction = self.at_rest(x, force)
        return u, direction


def start_state(p):
    """Base at rest at 0, the body at x_start with v_start (the impact)."""
    u = [0.0, 0.0, p["x_start"], p["v_start"], 0.0]
    if p["v_start"] != 0.0:
        return u, 1 if p["v_start"] > 0 else -1
    return u, TwoMass(p).at_rest(p["x_start"], mount_force(p, 0.0, 0.0, 0.0))


def two_mass_samples(held, c=MOUNT_C, step=STEP, stop=STOP):
    """The two-mass system with the mount and the ground, solved by scipy and sampled
    every `step`: with `held`, the master's coupling (the mount force from x_base, v_base
    at each point, held over the step); without, the whole system as one ODE."""
    p = parameters()
    model = TwoMass(p)
    u, direction = start_state(p)
    out = [u]
    for i in range(int(round(stop / step))):
        if held:
            force = mount_force(p, i * step, u[0], u[1], c)
            # A new held force decides stick or slip afresh.
            if direction == 0 or u[3] == u[1]:
                direction = model.at_rest(u[2] - u[0], force)
            force_fn = lambda t, xb, vb, f=force: f  # noqa: E731
        else:
            force_fn = lambda t, xb, vb: mount_force(p, t, xb, vb, c)  # noqa: E731
        u, direction = model.advance(i * step, (i + 1) * step, u, direction, force_fn)
        out.append(u)
    return np.array(out)


def monolithic(c=MOUNT_C, step=STEP, stop=STOP):
    """The whole system as one ODE (ground, mount, base, body): the physical answer."""
    return two_mass_samples(False, c, step, stop)


def held_force_exact(c=MOUNT_C, step=STEP, stop=STOP):
    """The master's held-force coupling solved exactly by scipy instead of by the FMU."""
    return two_mass_samples(True, c, step, stop)


def relative_and_base(states):
    """(x, x_base) columns from two-mass states."""
    states = np.asarray(states)
    return states[:, 2] - states[:, 0], states[:, 0]


# --- the FMU in two masters -------------------------------------------------------------

def fmpy_master(c=MOUNT_C, step=STEP, stop=STOP, tolerance=1e-10):
    """Explicit co-simulation with fmpy's FMU2Slave: set F_ext, doStep, read x_base, v_base.
    Returns an array of (t, x, x_base)."""
    p = parameters()
    fmu, vr = H.co_simulation_instance("coupling")
    try:
        fmu.setupExperiment(tolerance=tolerance, startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr["m_base"]], [M_BASE])
        fmu.setReal([vr["F_ext"]], [mount_force(p, 0.0, 0.0, 0.0, c)])
        fmu.exitInitializationMode()
        rows = []
        n = int(round(stop / step))
        for i in range(n + 1):
            t = i * step
            x, x_base, v_base = fmu.getReal([vr["x"], vr["x_base"], vr["v_base"]])
            rows.append((t, x, x_base))
            if i == n:
                break
            fmu.setReal([vr["F_ext"]], [mount_force(p, t, x_base, v_base, c)])
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
        fmu.terminate()
    finally:
        # fmpy's freeInstance() also unloads the library; the process keeps no handle.
        fmu.freeInstance()
    return np.array(rows)


def libcosim_master(c=MOUNT_C, step=STEP, stop=STOP):
    """The same loop in libcosim: libcosim steps the FMU (its own fixed-step algorithm,
    1 ms); after each step the mount force is computed from the observed x_base, v_base
    and given to the FMU's F_ext by libcosim's override manipulator. Returns (t, x, x_base)
    after each step (libcosim initializes the FMU in its first step)."""
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    import libcosimpy.CosimExecution as E
    import libcosimpy.CosimManipulator as M
    import libcosimpy.CosimObserver as O
    import libcosimpy.CosimSlave as S

    ns = 1_000_000_000
    p = parameters()
    execution = E.CosimExecution.from_step_size(step_size=int(round(step * ns)))
    slave = S.CosimLocalSlave(fmu_path=str(H.require_fmu()), instance_name="isolator")
    index = execution.add_local_slave(local_slave=slave)
    vr = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    assert execution.real_initial_value(index, vr["m_base"], M_BASE)
    assert execution.real_initial_value(index, vr["F_ext"], mount_force(p, 0.0, 0.0, 0.0, c))
    observer = O.CosimObserver.create_last_value()
    assert execution.add_observer(observer)
    manipulator = M.CosimManipulator.create_override()
    assert execution.add_manipulator(manipulator=manipulator)
    rows = []
    for i in range(1, int(round(stop / step)) + 1):
        assert execution.step()
        x, x_base, v_base = observer.last_real_values(
            index, [vr["x"], vr["x_base"], vr["v_base"]])
        rows.append((i * step, x, x_base))
        force = mount_force(p, i * step, x_base, v_base, c)
        assert manipulator.slave_real_values(index, [vr["F_ext"]], [force])
    return np.array(rows)


def compare():
    """All four solutions and the differences between them."""
    mono = monolithic()
    held = held_force_exact()
    x_mono, xb_mono = relative_and_base(mono)
    x_held, xb_held = relative_and_base(held)
    fm = fmpy_master()
    lc = libcosim_master()
    worst = lambda a, b: float(np.nanmax(np.abs(np.asarray(a) - np.asarray(b))))
    return dict(
        t=fm[:, 0], x_mono=x_mono, xb_mono=xb_mono, x_held=x_held, xb_held=xb_held,
        x_fmpy=fm[:, 1], xb_fmpy=fm[:, 2],
        x_libcosim=np.concatenate([[fm[0, 1]], lc[:, 1]]), xb_libcosim=np.concatenate([[0.0], lc[:, 2]]),
        fmpy_vs_held=max(worst(fm[:, 1], x_held), worst(fm[:, 2], xb_held)),
        libcosim_vs_held=max(worst(lc[:, 1], x_held[1:]), worst(lc[:, 2], xb_held[1:])),
        fmpy_vs_monolithic=max(worst(fm[:, 1], x_mono), worst(fm[:, 2], xb_mono)),
        held_vs_monolithic=max(worst(x_held, x_mono), worst(xb_held, xb_mono)),
        x_max=float(np.max(fm[:, 1])),
    )


def main():
    r = compare()
    soft_held = held_force_exact(c=2000.0)
    soft_mono = monolithic(c=2000.0)
    soft = max(float(np.max(np.abs(a - b))) for a, b in
               zip(relative_and_base(soft_held), relative_and_base(soft_mono)))
    rows = [
        ["fmpy master vs held-force exact", H.fmt(r["fmpy_vs_held"], 3)],
        ["libcosim master vs held-force exact", H.fmt(r["libcosim_vs_held"], 3)],
        ["fmpy master vs monolithic", H.fmt(r["fmpy_vs_monolithic"], 3)],
        ["held-force exact vs monolithic (the coupling's own error)",
         H.fmt(r["held_vs_monolithic"], 3)],
        ["the same with c = 2000 N.s/m", H.fmt(soft, 3)],
    ]
    fig, ax = H.new_figure("Isolator on a 50 kg base, ground pulse 1 m/s over 100 ms",
                           "t [s]", "displacement [m]")
    ax.plot(r["t"], r["x_mono"], label="x, monolithic")
    ax.plot(r["t"], r["x_fmpy"], "--", label="x, fmpy master (1 ms, held F_ext)")
    ax.plot(r["t"], r["xb_mono"], label="x_base, monolithic")
    ax.plot(r["t"], r["xb_fmpy"], "--", label="x_base, fmpy master")
    ax.legend()
    H.save_figure(fig, NAME)
    H.write_report(NAME, "Force coupling through a stiff mount",
                   [("Largest differences over 0.4 s (m, x and x_base)",
                     H.markdown_table(["comparison", "max |difference| [m]"], rows))],
                   ["t", "x_monolithic", "x_fmpy", "x_libcosim", "x_base_monolithic",
                    "x_base_fmpy"],
                   np.column_stack([r["t"], r["x_mono"], r["x_fmpy"], r["x_libcosim"],
                                    r["xb_mono"], r["xb_fmpy"]]).tolist(),
                   figures=[(NAME + ".png", "x and x_base: monolithic and the fmpy master")])
    for name, value in rows:
        print(f"{name}: {value} m")


if __name__ == "__main__":
    H.run_script(main)
