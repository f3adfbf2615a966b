"""Mutation check of the physics and control tests: each coefficient of the plant changed by +-20 % (or its
sign flipped), and the signs of the controllers' feedback that no other test pinned, must make their test
fail. Not a test itself (pytest does not collect it): a tool that prints the table kept in docs/physics.md
("Mutation check").

    python tests/physics/mutate.py [NAME ...]        # all mutations, or those whose name contains NAME

Each mutation is applied to a copy of the code packages (``physics/``, ``mission/``, ``autopilot/``,
``gcs_bridge/``, ``slung_sitl/``) and of the named tests' folders in a temporary directory (the working tree
is never touched), which runs the named tests with its own numba cache; a mutation "is killed" when they
fail. About a minute per mutation (numba recompiles the mutated kernel).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# (name, file, old text, new text, tests)
WATER = "tests/physics/test_physics_water_terms.py"
WATER0 = "tests/physics/test_physics_water.py"
ROT = "tests/physics/test_physics_rotors.py"
CAB = "tests/physics/test_physics_cable.py"
LAND = "tests/physics/test_physics_landing.py"
DITCH = "tests/physics/test_physics_ditching.py"
SHORE = "tests/physics/test_physics_shores.py"
FAULT = "tests/physics/test_physics_faults.py"
WIN = "tests/physics/test_physics_winch.py"
FLIGHT_SWING = "tests/autopilot/test_flight.py::test_every_controller_damps_a_swing_alike_on_both_axes_and_the_lqr_fastest"
LATENCY = "tests/autopilot/test_control_margins.py::test_the_flown_plant_tolerates_more_latency_than_the_seed"
D_, C_, E_ = "physics/dynamics.py", "physics/canister.py", "physics/events.py"
R_, H_, T_, P_ = "physics/rotor.py", "physics/hull.py", "physics/terrain.py", "physics/params.py"
W_ = "physics/winch.py"
DR_ = "physics/drive.py"
LQR_ = "autopilot/control/lqr.py"
PACKAGES = ("physics", "mission", "autopilot", "gcs_bridge", "slung_sitl")
MUTATIONS = [
    ("water drag x1.2", C_, "kw = 0.5 * cd_w * rho_w * un", "kw = 0.6 * cd_w * rho_w * un", WATER),
    ("water drag x0.8", C_, "kw = 0.5 * cd_w * rho_w * un", "kw = 0.4 * cd_w * rho_w * un", WATER),
    ("water drag sign", C_, "ux, uy, uz = cx - vp0, cy - vp1, cz - vp2", "ux, uy, uz = vp0 - cx, vp1 - cy, vp2 - cz", WATER),
    ("wetted side area x1.2", C_, "    return a_side, a_top", "    return 1.2 * a_side, a_top", WATER),
    ("wetted top area x1.2", C_, "    return a_side, a_top", "    return a_side, 1.2 * a_top", WATER),
    ("added mass x1.2", D_, "meff = mass + p[P.ADDED_MASS] * 0.5 *", "meff = mass + p[P.ADDED_MASS] * 0.6 *", WATER),
    ("added mass x0.8", D_, "meff = mass + p[P.ADDED_MASS] * 0.5 *", "meff = mass + p[P.ADDED_MASS] * 0.4 *", WATER),
    ("added mass sign", D_, "meff = mass + p[P.ADDED_MASS] * 0.5 *", "meff = mass - p[P.ADDED_MASS] * 0.5 *", WATER),
    ("added mass in the jerk x1.2", E_, "mass += p[P.ADDED_MASS] * 0.5 * p[P.RHO_W] * cap_volume(h, r)",
     "mass += p[P.ADDED_MASS] * 0.6 * p[P.RHO_W] * cap_volume(h, r)", WATER),
    ("current azimuth (sin/cos swapped)", D_, "return u * sp * math.cos(az), u * sp * math.sin(az), u * math.cos(pol)",
     "return u * sp * math.sin(az), u * sp * math.cos(az), u * math.cos(pol)", WATER),
    ("current speed x1.2", D_, "    u = env[off + LAW.SPEED]\n", "    u = 1.2 * env[off + LAW.SPEED]\n", WATER),
    ("current direction sign", D_, "return u * sp * math.cos(az), u * sp * math.sin(az), u * math.cos(pol)",
     "return -u * sp * math.cos(az), -u * sp * math.sin(az), u * math.cos(pol)", WATER),
    ("buoyancy x1.2", D_, "    buoy = p[P.RHO_W] * g * vsub\n", "    buoy = 1.2 * p[P.RHO_W] * g * vsub\n", WATER0),
    ("cap volume x1.2", C_, "    return math.pi * h * h * (3.0 * r - h) / 3.0", "    return 1.2 * math.pi * h * h * (3.0 * r - h) / 3.0",
     WATER0),
    ("fill rate x1.2", C_, "return cd_inlet * a_inlet * math.sqrt(2.0 * g * dh)",
     "return 1.2 * cd_inlet * a_inlet * math.sqrt(2.0 * g * dh)", WATER0),
    ("ground effect R/4z -> R/4.8z", R_, "q = radius / (4.0 * zz)", "q = radius / (4.8 * zz)", ROT),
    ("ground effect sign", R_, "return 1.0 / (1.0 - s)", "return 1.0 / (1.0 + s)", ROT),
    ("quadrotor ground effect: neighbours' images x1.2", R_, "s += r2z / (near * math.sqrt(near))",
     "s += 1.2 * r2z / (near * math.sqrt(near))", ROT),
    ("quadrotor ground effect: opposite rotor's image x1.2", R_, "(0.5 + 2.0 * kb)", "(0.6 + 2.0 * kb)", ROT),
    ("quadrotor ground effect: body lift K_b x1.2", P_, '("rotor", "ground_kb", 2.0,', '("rotor", "ground_kb", 2.4,', ROT),
    ("quadrotor ground effect: body lift K_b x0.8", P_, '("rotor", "ground_kb", 2.0,', '("rotor", "ground_kb", 1.6,', ROT),
    ("quadrotor ground effect: rotor spacing x1.2", P_, "return math.sqrt(2.0) * self.vehicle_arm_length",
     "return 1.2 * math.sqrt(2.0) * self.vehicle_arm_length", ROT),
    ("inflow momentum 2 lam_c x1.2", R_, "bq = 2.0 * lam_c + k", "bq = 2.4 * lam_c + k", ROT),
    ("inflow lift slope x1.2", P_, "LIFT_SLOPE = 5.73", "LIFT_SLOPE = 6.876", ROT),
    ("inflow axial velocity sign", DR_, "vbz = R02 * ra0 + R12 * ra1 + R22 * ra2", "vbz = -(R02 * ra0 + R12 * ra1 + R22 * ra2)", ROT),
    ("inflow pitch-rate sign", DR_, "        T1 *= inflow_factor(vbz - qr * l, om1, Rr, ik, ith, ict0)\n"
     "        T2 *= inflow_factor(vbz - pr * l, om2, Rr, ik, ith, ict0)\n"
     "        T3 *= inflow_factor(vbz + qr * l, om3, Rr, ik, ith, ict0)",
     "        T1 *= inflow_factor(vbz + qr * l, om1, Rr, ik, ith, ict0)\n"
     "        T2 *= inflow_factor(vbz - pr * l, om2, Rr, ik, ith, ict0)\n"
     "        T3 *= inflow_factor(vbz - qr * l, om3, Rr, ik, ith, ict0)", ROT),
    ("inflow pitch-rate sign (the flown plant's latency tolerance)", DR_,
     "        T1 *= inflow_factor(vbz - qr * l, om1, Rr, ik, ith, ict0)\n"
     "        T2 *= inflow_factor(vbz - pr * l, om2, Rr, ik, ith, ict0)\n"
     "        T3 *= inflow_factor(vbz + qr * l, om3, Rr, ik, ith, ict0)",
     "        T1 *= inflow_factor(vbz + qr * l, om1, Rr, ik, ith, ict0)\n"
     "        T2 *= inflow_factor(vbz - pr * l, om2, Rr, ik, ith, ict0)\n"
     "        T3 *= inflow_factor(vbz - qr * l, om3, Rr, ik, ith, ict0)", LATENCY),
    ("inflow roll-rate sign", DR_, "        T2 *= inflow_factor(vbz - pr * l, om2, Rr, ik, ith, ict0)\n"
     "        T3 *= inflow_factor(vbz + qr * l, om3, Rr, ik, ith, ict0)\n"
     "        T4 *= inflow_factor(vbz + pr * l, om4, Rr, ik, ith, ict0)",
     "        T2 *= inflow_factor(vbz + pr * l, om2, Rr, ik, ith, ict0)\n"
     "        T3 *= inflow_factor(vbz + qr * l, om3, Rr, ik, ith, ict0)\n"
     "        T4 *= inflow_factor(vbz - pr * l, om4, Rr, ik, ith, ict0)", ROT),
    ("rotor drag x1.2", D_, "k_sum = krd * (om1 + om2 + om3 + om4)", "k_sum = 1.2 * krd * (om1 + om2 + om3 + om4)", ROT),
    ("rotor drag sign", D_, "k_sum = krd * (om1 + om2 + om3 + om4)", "k_sum = -krd * (om1 + om2 + om3 + om4)", ROT),
    ("gyro inertia x1.2", P_, "return self.motor_jp + self.motor_gear_sign * self.motor_gear_ratio * self.motor_jm",
     "return 1.2 * (self.motor_jp + self.motor_gear_sign * self.motor_gear_ratio * self.motor_jm)", ROT),
    ("gyro gear sign", P_, "return self.motor_jp + self.motor_gear_sign * self.motor_gear_ratio * self.motor_jm",
     "return self.motor_jp - self.motor_gear_sign * self.motor_gear_ratio * self.motor_jm", ROT),
    ("cable stiffness x1.2", D_, "T = k_cable * (dist - L)", "T = 1.2 * k_cable * (dist - L)", CAB),
    ("cable damping x1.2", D_, "+ c_cable * (n0 * dd0", "+ 1.2 * c_cable * (n0 * dd0", CAB),
    ("rigid snatch equivalent x1.2", E_, "aux[AUX.SN_F] = J * math.sqrt(k * denom)",
     "aux[AUX.SN_F] = 1.2 * J * math.sqrt(k * denom)", CAB),
    ("leg stiffness x1.2", H_, "k, c, mu, cs = p[P.K_LEG], p[P.C_LEG]", "k, c, mu, cs = 1.2 * p[P.K_LEG], p[P.C_LEG]", LAND),
    ("leg stiffness x0.8", H_, "k, c, mu, cs = p[P.K_LEG], p[P.C_LEG]", "k, c, mu, cs = 0.8 * p[P.K_LEG], p[P.C_LEG]", LAND),
    ("leg damping x1.2", H_, "k, c, mu, cs = p[P.K_LEG], p[P.C_LEG]", "k, c, mu, cs = p[P.K_LEG], 1.2 * p[P.C_LEG]", LAND),
    ("leg damping x0.8", H_, "k, c, mu, cs = p[P.K_LEG], p[P.C_LEG]", "k, c, mu, cs = p[P.K_LEG], 0.8 * p[P.C_LEG]", LAND),
    ("foot spread x1.2", H_, "bx, by, bz = p[P.R_FOOT] * ca, p[P.R_FOOT] * sa, -p[P.H_LEG]",
     "bx, by, bz = 1.2 * p[P.R_FOOT] * ca, 1.2 * p[P.R_FOOT] * sa, -p[P.H_LEG]", LAND),
    ("foot spread x0.8", H_, "bx, by, bz = p[P.R_FOOT] * ca, p[P.R_FOOT] * sa, -p[P.H_LEG]",
     "bx, by, bz = 0.8 * p[P.R_FOOT] * ca, 0.8 * p[P.R_FOOT] * sa, -p[P.H_LEG]", LAND),
    ("friction x1.2", H_, "ff = min(mu * fn, c_slip * tn)", "ff = min(1.2 * mu * fn, c_slip * tn)", SHORE),
    ("friction x0.8", H_, "ff = min(mu * fn, c_slip * tn)", "ff = min(0.8 * mu * fn, c_slip * tn)", SHORE),
    ("hard landing speed limit x1.2", E_, "if aux[AUX.TD_V] > p[P.HARD_V]", "if aux[AUX.TD_V] > 1.2 * p[P.HARD_V]", LAND),
    ("hard landing speed limit x0.8", E_, "if aux[AUX.TD_V] > p[P.HARD_V]", "if aux[AUX.TD_V] > 0.8 * p[P.HARD_V]", LAND),
    ("seed snap equivalent peak x1.2", E_, "v_td * math.sqrt(4.0 * p[P.K_LEG] * M)", "v_td * math.sqrt(4.8 * p[P.K_LEG] * M)", LAND),
    ("frame buoyancy x1.2", H_, "b = rho * g * p[P.FRAME_V] * share * f", "b = 1.2 * rho * g * p[P.FRAME_V] * share * f", DITCH),
    ("frame drag x1.2", H_, "kd = 0.5 * rho * p[P.FRAME_CDA]", "kd = 0.6 * rho * p[P.FRAME_CDA]", DITCH),
    ("frame hub share x1.2", H_, "FRAME_HUB_SHARE = 0.6", "FRAME_HUB_SHARE = 0.72", DITCH),
    ("frame current direction sign", H_, "        ux = cx - (v0 + R00 * wb0 + R01 * wb1 + R02 * wb2)\n"
     "        uy = cy - (v1 + R10 * wb0 + R11 * wb1 + R12 * wb2)",
     "        ux = -cx - (v0 + R00 * wb0 + R01 * wb1 + R02 * wb2)\n"
     "        uy = -cy - (v1 + R10 * wb0 + R11 * wb1 + R12 * wb2)", DITCH),
    ("propeller water torque x1.2", D_, "tw = p[P.ROTOR_WATER] * fw * om", "tw = 1.2 * p[P.ROTOR_WATER] * fw * om", DITCH),
    ("bank slope x1.2 (run per rise)", T_, "    sa = -(zsb - zb) * cot        # the bank meets the bottom\n"
     "    sb = (ztop - zsb) * cot       # the bank meets the ground",
     "    sa = -(zsb - zb) * 1.2 * cot        # the bank meets the bottom\n"
     "    sb = (ztop - zsb) * 1.2 * cot       # the bank meets the ground", SHORE),
    ("bank normal sign", T_, "        ns, nz = (s - qs) / dist, (pz - qz) / dist", "        ns, nz = -(s - qs) / dist, (pz - qz) / dist",
     SHORE),
    ("motor multiplier x1.2", D_, "Vm = (V[0] * p[mm], V[1] * p[mm + 1], V[2] * p[mm + 2], V[3] * p[mm + 3])",
     "Vm = (V[0] * 1.2 * p[mm], V[1] * 1.2 * p[mm + 1], V[2] * 1.2 * p[mm + 2], V[3] * 1.2 * p[mm + 3])", FAULT),
    ("motor multiplier to the wrong motor", D_, "V[1] * p[mm + 1], V[2] * p[mm + 2]", "V[1] * p[mm + 2], V[2] * p[mm + 1]",
     FAULT),
    ("state-of-charge offset sign", D_, "/ p[P.CAP_C] - p[P.SOC_OFS]", "/ p[P.CAP_C] + p[P.SOC_OFS]", FAULT),
    ("inlet clog x1.2", D_, "p[P.CD_INLET] * p[P.FILL_MUL]", "p[P.CD_INLET] * 1.2 * p[P.FILL_MUL]", FAULT),
    ("snag stiffness x1.2", C_, "return (-k * (xl[0] - anchor[0])", "k = 1.2 * k\n    return (-k * (xl[0] - anchor[0])",
     FAULT),
    ("snag damping x0", C_, "c = 2.0 * math.sqrt(k * meff)", "c = 0.0 * math.sqrt(k * meff)", FAULT),
    ("snag breaking force x1.2", E_, "if pull > p[P.SNAG_F]:", "if pull > 1.2 * p[P.SNAG_F]:", FAULT),
    # ---- the winch (issue 29 part 1)
    ("winch: rod tension's l_dot^2/l x1.2", D_, "T = (nd0 + (vd2 - ldot * ldot) / dist - lddot) / denom",
     "T = (nd0 + (vd2 - 1.2 * ldot * ldot) / dist - lddot) / denom", WIN + "::test_production_matches_the_lagrangian_with_a_prescribed_length"),
    ("winch: rod tension's l_ddot x1.2", D_, "T = (nd0 + (vd2 - ldot * ldot) / dist - lddot) / denom",
     "T = (nd0 + (vd2 - ldot * ldot) / dist - 1.2 * lddot) / denom", WIN + "::test_production_matches_the_lagrangian_with_a_prescribed_length"),
    ("winch: speed loop tau x1.2", W_, "return (u - ldot) / tau", "return (u - ldot) / (1.2 * tau)",
     WIN + "::test_the_drums_speed_loop_and_rate_limit"),
    ("winch: speed loop tau x0.8", W_, "return (u - ldot) / tau", "return (u - ldot) / (0.8 * tau)",
     WIN + "::test_the_drums_speed_loop_and_rate_limit"),
    ("winch: payout end approach 1/(4 tau) x1.2", W_, "u = min(u, (lmax - L) / (4.0 * tau))",
     "u = min(u, (lmax - L) / (4.8 * tau))", WIN + "::test_the_drum_stops_at_its_ends"),
    ("winch: payout end approach 1/(4 tau) x0.8", W_, "u = min(u, (lmax - L) / (4.0 * tau))",
     "u = min(u, (lmax - L) / (3.2 * tau))", WIN + "::test_the_drum_stops_at_its_ends"),
    ("winch: reel-in end approach 1/(4 tau) x1.2", W_, "u = max(u, (lmin - L) / (4.0 * tau))",
     "u = max(u, (lmin - L) / (4.8 * tau))", WIN + "::test_the_drum_stops_at_its_ends"),
    ("winch: rate limit x1.2", W_, "cmd = min(max(cmd, -vmax), vmax)", "cmd = min(max(cmd, -1.2 * vmax), 1.2 * vmax)",
     WIN + "::test_the_drums_speed_loop_and_rate_limit"),
    ("winch: stall tension x1.2", W_, "tension > p[P.WINCH_FMAX]", "tension > 1.2 * p[P.WINCH_FMAX]",
     WIN + "::test_reeling_in_against_more_than_the_stall_tension_stops_and_brakes"),
    ("winch: stall tension x0.8", W_, "tension > p[P.WINCH_FMAX]", "tension > 0.8 * p[P.WINCH_FMAX]",
     WIN + "::test_reeling_in_against_more_than_the_stall_tension_stops_and_brakes"),
    ("winch: the jerk's target l_dot x1.2", E_, "J = (vrel - cable_rate(x, p)) / denom",
     "J = (vrel - 1.2 * cable_rate(x, p)) / denom", WIN + "::test_the_snap_onto_a_line_being_reeled_in_conserves_momentum"),
    ("winch: work -T l_dot x1.2", D_, "dx[X.WWORK] = -T * ldot", "dx[X.WWORK] = -1.2 * T * ldot",
     WIN + "::test_energy_bookkeeping_includes_the_winchs_work"),
    ("winch: elastic EA/l x1.2", D_, "k_cable = p[P.CABLE_EA] / L", "k_cable = 1.2 * p[P.CABLE_EA] / L",
     WIN + "::test_the_elastic_cable_on_a_moving_length"),
    ("winch: elastic EA/l x0.8", D_, "k_cable = p[P.CABLE_EA] / L", "k_cable = 0.8 * p[P.CABLE_EA] / L",
     WIN + "::test_the_elastic_cable_on_a_moving_length"),
    ("winch: elastic damping's l_dot x1.2", D_, "n2 * dd2 - ldot)", "n2 * dd2 - 1.2 * ldot)",
     WIN + "::test_the_elastic_cable_on_a_moving_length"),
    ("winch: cable air drag 1/2 rho C_d d x1.2", P_, "p[Lx.P.CABLE_CDA] = (0.5 * self.air_density",
     "p[Lx.P.CABLE_CDA] = (0.6 * self.air_density", WIN + "::test_the_cables_air_drag"),
    ("winch: cable air drag 1/2 rho C_d d x0.8", P_, "p[Lx.P.CABLE_CDA] = (0.5 * self.air_density",
     "p[Lx.P.CABLE_CDA] = (0.4 * self.air_density", WIN + "::test_the_cables_air_drag"),
    ("winch: cable air drag's share at each end x1.2", W_, "k = 0.5 * cda * dry *", "k = 0.6 * cda * dry *",
     WIN + "::test_the_cables_air_drag"),
    ("winch: cable air drag's dry length x1.2", W_, "dist * (a2 - zs) / (a2 - xl[2])", "1.2 * dist * (a2 - zs) / (a2 - xl[2])",
     WIN + "::test_the_cables_air_drag"),
    # ---- the controllers' signs no other test pinned (issue 31)
    ("LQR swing feedback sign, pitch axis", LQR_, "th - thr, dth, a, da, Um2, ix)", "th - thr, dth, -a, -da, Um2, ix)",
     FLIGHT_SWING),
    ("LQR swing feedback sign, roll axis", LQR_, "-phi - phr, -dphi, b, db, -Um1, iy)", "-phi - phr, -dphi, -b, -db, -Um1, iy)",
     FLIGHT_SWING),
]


def run(names: list[str]) -> int:
    todo = [m for m in MUTATIONS if not names or any(n in m[0] for n in names)]
    base = Path(tempfile.mkdtemp(prefix="slung-mutate-"))
    work = base / "repo"
    env = dict(os.environ, PYTHONPATH=str(work), NUMBA_CACHE_DIR=str(base / "cache"), PYTHONDONTWRITEBYTECODE="1")
    rows = []
    try:
        for name, rel, old, new, tests in todo:
            if work.exists():
                shutil.rmtree(work)
            for pkg in PACKAGES:
                shutil.copytree(ROOT / pkg, work / pkg, ignore=shutil.ignore_patterns("__pycache__"))
            test_dirs = {"tests/physics", str(Path(tests.split("::")[0]).parent)}
            for d in sorted(test_dirs):
                shutil.copytree(ROOT / d, work / d, ignore=shutil.ignore_patterns("__pycache__"))
            shutil.copy(ROOT / "pyproject.toml", work / "pyproject.toml")     # (markers; not the root conftest)
            path = work / rel
            text = path.read_text()
            if text.count(old) < 1:
                rows.append((name, rel, "NOT APPLIED (text not found)"))
                continue
            path.write_text(text.replace(old, new))
            t0 = time.perf_counter()
            r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", "--rootdir",
                                str(work), str(work) + "/" + tests], cwd=work, env=env, capture_output=True, text=True)
            last = (r.stdout.strip().splitlines() or [""])[-1]
            # killed: a test failed (an error collecting or running them is no kill: the copy is broken)
            verdict = ("killed" if " failed" in last else "ERROR (not a kill)") if r.returncode != 0 else "SURVIVED"
            rows.append((name, rel, f"{verdict}: {last} ({time.perf_counter() - t0:.0f} s)"))
            print(f"{name:36s} {rel:20s} {rows[-1][2]}", flush=True)
    finally:
        shutil.rmtree(base, ignore_errors=True)
    print("\n| mutation | file | result |\n|---|---|---|")
    for name, rel, res in rows:
        print(f"| {name} | `{rel}` | {res} |")
    return 0 if all("killed" in r[2] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(run(sys.argv[1:]))
