"""The plant's hybrid events, called by the step of ``physics.integrator``: the rigid cable's slack -> taut
snap (located inside the step, then a momentum-conserving impulse), the latches (the quad landed, the
canister held by static friction) and the event registers (layout ``AUX[EV_FIRST:]``: touchdowns,
snatches, ditching) that follow the state. numba kernels (docs/physics.md, "Cable" and "Landing
contact").
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

from physics.canister import cap_volume
from physics.dynamics import clamp, derivatives, rk4_plain
from physics.geometry import rotation
from physics.jit import kernel
from physics.layout import AUX, P, X
from physics.terrain import water_index

# a quad resting on its contact points latches as landed below these speeds and accelerations
REST_V, REST_W, REST_A, REST_WD = 2e-3, 2e-2, 0.05, 0.5
# a touchdown less than this after the last ground contact is a bounce of the same landing, s
BOUNCE_T = 1.0



# ---- the cable ------------------------------------------------------------------------------------

@kernel(inline="always")
def cable_dist(x, p, R):
    """Attachment-to-load distance |d| (R: scratch, left holding the rotation of x)."""
    rotation(x[X.EUL], x[X.EUL + 1], x[X.EUL + 2], R)
    sB2 = -p[P.R_PEN]
    dist2 = 0.0
    for k in range(3):
        dk = x[X.LPOS + k] - (x[X.POS + k] + R[k, 2] * sB2)
        dist2 += dk * dk
    return math.sqrt(dist2)


@kernel(inline="always")
def cable_len(x, p):
    """The cable's length L: the parameter's, or with the winch fitted the drum's state L(t)."""
    return x[X.LEN] if p[P.WINCH] > 0.5 else p[P.L_CABLE]


@kernel(inline="always")
def cable_rate(x, p):
    """dL/dt of the cable's length (0 without the winch or with its brake on)."""
    return x[X.LDOT] if p[P.WINCH] > 0.5 and x[X.WBRAKE] < 0.5 else 0.0


@kernel
def impulse_taut(x, p, R, water):
    """Make the relative velocity along the cable its length's rate dL/dt (zero without a winch) with an
    impulse along it (momentum-conserving), after projecting the load onto |d| = L (``R``: the rotation
    of ``x``). The load's inertia includes
    the added mass of its wetted part, as in :func:`physics.dynamics.derivatives`. Returns (impulse N s
    (>= 0 pulls the pair together), 1 / reduced mass of the pair along the cable, 1/kg)."""
    wpoly, wstart, wsurf, wtab = water
    rpen = p[P.R_PEN]
    L = cable_len(x, p)
    M = p[P.M]
    Ixx, Iyy = p[P.IXX], p[P.IYY]
    hold_quad = p[P.HOLD_QUAD] > 0.5 or x[X.LANDED] > 0.5
    hold_att = hold_quad or p[P.HOLD_ATT] > 0.5
    sB2 = -rpen
    att0 = x[X.POS] + R[0, 2] * sB2
    att1 = x[X.POS + 1] + R[1, 2] * sB2
    att2 = x[X.POS + 2] + R[2, 2] * sB2
    dv0 = x[X.LPOS] - att0
    dv1 = x[X.LPOS + 1] - att1
    dv2 = x[X.LPOS + 2] - att2
    dist = math.sqrt(dv0 ** 2 + dv1 ** 2 + dv2 ** 2)
    if dist < 1e-12:
        return 0.0, 0.0
    n0 = dv0 / dist
    n1 = dv1 / dist
    n2 = dv2 / dist
    # project the load onto the sphere |d| = L
    x[X.LPOS] = att0 + L * n0
    x[X.LPOS + 1] = att1 + L * n1
    x[X.LPOS + 2] = att2 + L * n2
    pr, qr = x[X.OMG], x[X.OMG + 1]
    wxs0 = qr * sB2
    wxs1 = -pr * sB2
    vrel = 0.0
    vrel += n0 * (x[X.LVEL] - (x[X.VEL] + R[0, 0] * wxs0 + R[0, 1] * wxs1))
    vrel += n1 * (x[X.LVEL + 1] - (x[X.VEL + 1] + R[1, 0] * wxs0 + R[1, 1] * wxs1))
    vrel += n2 * (x[X.LVEL + 2] - (x[X.VEL + 2] + R[2, 0] * wxs0 + R[2, 1] * wxs1))
    mass = p[P.M_SHELL] + p[P.RHO_W] * x[X.FILL]
    wb = water_index(x[X.LPOS], x[X.LPOS + 1], wpoly, wstart, wtab)
    if wb >= 0:
        r = p[P.R_LOAD]
        h = min(max(wsurf[wb] - (x[X.LPOS + 2] - r), 0.0), 2.0 * r)
        mass += p[P.ADDED_MASS] * 0.5 * p[P.RHO_W] * cap_volume(h, r)
    nb0 = R[0, 0] * n0 + R[1, 0] * n1 + R[2, 0] * n2
    nb1 = R[0, 1] * n0 + R[1, 1] * n1 + R[2, 1] * n2
    sxn0 = -sB2 * nb1
    sxn1 = sB2 * nb0
    denom = 1.0 / mass
    if not hold_quad:
        denom += 1.0 / M
        if not hold_att:
            denom += sxn0 * sxn0 / Ixx + sxn1 * sxn1 / Iyy
    if p[P.WINCH] > 0.5:
        J = (vrel - cable_rate(x, p)) / denom
    else:
        J = vrel / denom
    x[X.LVEL] -= J * n0 / mass
    x[X.LVEL + 1] -= J * n1 / mass
    x[X.LVEL + 2] -= J * n2 / mass
    if not hold_quad:
        x[X.VEL] += J * n0 / M
        x[X.VEL + 1] += J * n1 / M
        x[X.VEL + 2] += J * n2 / M
        if not hold_att:
            x[X.OMG] += J * sxn0 / Ixx
            x[X.OMG + 1] += J * sxn1 / Iyy
    return J, denom


@kernel
def locate_taut(t, x0, k10, dt, d0, d1, V, p, env, water, noise, xe, aux, buf, R):
    """The instant tau in (0, dt] at which |d| = L (the cable snaps taut) inside a step from ``x0`` (k10 =
    f(t, x0)) whose start is slack (|d| - L = ``d0`` < 0) and end taut (``d1`` = |d| - L > 0; with the
    winch, L = L(t) is integrated with the rest, so the root is of |d(t)| - L(t)): Illinois regula falsi
    on RK4 sub-steps from the step start. ``xe`` receives the state there. Where rounding far from the
    origin stops it short of |d| = L with the last iterate past it, the bracket's near end is taken
    instead, so that the projection never moves the load far."""
    lo, flo, hi, fhi = 0.0, d0, dt, d1
    side = 0
    fe = flo
    tau = lo
    for _ in range(40):
        tau = lo - flo * (hi - lo) / (fhi - flo)
        rk4_plain(t, x0, k10, tau, V, p, env, water, noise, xe, aux, buf)
        fe = cable_dist(xe, p, R) - cable_len(xe, p)
        if abs(fe) < 1e-13 or hi - lo < 1e-15:
            break
        if fe > 0.0:
            hi, fhi = tau, fe
            if side == 1:
                flo *= 0.5
            side = 1
        else:
            lo, flo = tau, fe
            if side == -1:
                fhi *= 0.5
            side = -1
    if fe >= 1e-13:
        tau = lo
        if lo > 0.0:
            rk4_plain(t, x0, k10, lo, V, p, env, water, noise, xe, aux, buf)
        else:
            for i in range(X.SIZE):
                xe[i] = x0[i]
    return tau


@kernel
def snap_taut(ts, h, xe, k1, V, p, env, water, noise, xout, aux, buf, R):
    """The cable snaps taut at time ``ts`` in the state ``xe`` (|d| >= L): an inelastic jerk conserving the
    pair's momentum (:func:`impulse_taut`, recorded as a snatch), then the rest of the step (``h`` s) on
    the taut branch into ``xout``. If the pair moves apart no more but its accelerations pull it
    together, the cable is slack again at once (rather than a rod pushing for the rest of the step)."""
    rotation(xe[X.EUL], xe[X.EUL + 1], xe[X.EUL + 2], R)
    J, den = impulse_taut(xe, p, R, water)
    if J >= 0.0:
        xe[X.TAUT] = 1.0
    derivatives(ts, xe, V, p, env, water, noise, k1, aux)
    if J > 0.0:
        _record_snatch(aux, J, den, p, cable_len(xe, p))
    if xe[X.TAUT] > 0.5 and aux[AUX.TENSION] < 0.0:
        xe[X.TAUT] = 0.0
        derivatives(ts, xe, V, p, env, water, noise, k1, aux)
    rk4_plain(ts, xe, k1, h, V, p, env, water, noise, xout, aux, buf)
    clamp(xout, p)
    rotation(xout[X.EUL], xout[X.EUL + 1], xout[X.EUL + 2], R)
    if xout[X.TAUT] > 0.5:
        impulse_taut(xout, p, R, water)


# ---- the latches ------------------------------------------------------------------------------------

@kernel
def touchdown(t, xout, k1, p, aux, R, water, vz_start, was_landed):
    """The quad's ground contact at the end of a step (time ``t``; ``k1``, ``aux``: the derivatives
    there; ``vz_start``, ``was_landed``: at its start). Seed contact (no legs): legs at the ground (or at
    the water surface, if it counts as ground) snap the quad level onto it and latch it landed. Compliant
    legs: the contact forces act in the derivatives; a quad that has come to rest on two or more points
    latches as landed (held exactly, no creep) until it is lifted or dragged. Records touchdowns;
    returns whether the state changed."""
    M, g = p[P.M], p[P.G]
    changed = False
    hleg = p[P.H_LEG]
    touched = False
    if p[P.LEGS] <= 0.5:
        zg = aux[AUX.GROUND] if p[P.WATER_GROUND] > 0.5 else aux[AUX.TERRAIN]
        if xout[X.LANDED] < 0.5 and p[P.HOLD_QUAD] < 0.5 and xout[X.POS + 2] - hleg <= zg and xout[X.VEL + 2] <= 0.0:
            changed = True
            touched = True
            v_td = -xout[X.VEL + 2]   # event registers: the impact's speed, equivalent peak on the legs
            _record_touchdown(aux, t, v_td, v_td * math.sqrt(4.0 * p[P.K_LEG] * M), p, False)
            if p[P.WATER_GROUND] > 0.5 and aux[AUX.QSURF] == aux[AUX.QSURF] and aux[AUX.DITCHED] < 0.5:
                aux[AUX.DITCHED] = 1.0      # "landed" on water
                aux[AUX.DITCH_T] = t
            xout[X.POS + 2] = zg + hleg
            for k in range(3):
                xout[X.VEL + k] = 0.0
                xout[X.OMG + k] = 0.0
            xout[X.EUL] = 0.0
            xout[X.EUL + 1] = 0.0
            if aux[AUX.LIFT] <= M * g:
                xout[X.LANDED] = 1.0
            if xout[X.TAUT] > 0.5 and p[P.CABLE_ELASTIC] < 0.5:
                rotation(0.0, 0.0, xout[X.EUL + 2], R)
                impulse_taut(xout, p, R, water)
        if xout[X.LANDED] > 0.5 or xout[X.POS + 2] - hleg - zg < 0.01:
            touched = True
            aux[AUX.TD_LAST] = t
    else:
        touched = xout[X.LANDED] > 0.5 or aux[AUX.LEGLOAD] > 0.0
        if touched:
            _record_touchdown(aux, t, -vz_start, aux[AUX.LEGLOAD], p, was_landed or aux[AUX.EV_INIT] < 0.5)
        if (xout[X.LANDED] < 0.5 and p[P.HOLD_QUAD] < 0.5 and aux[AUX.NCONTACT] >= 2
                and aux[AUX.LIFT] <= M * g):
            vq = math.sqrt(xout[X.VEL] ** 2 + xout[X.VEL + 1] ** 2 + xout[X.VEL + 2] ** 2)
            wq = math.sqrt(xout[X.OMG] ** 2 + xout[X.OMG + 1] ** 2 + xout[X.OMG + 2] ** 2)
            aq = math.sqrt(k1[X.VEL] ** 2 + k1[X.VEL + 1] ** 2 + k1[X.VEL + 2] ** 2)
            wdq = math.sqrt(k1[X.OMG] ** 2 + k1[X.OMG + 1] ** 2 + k1[X.OMG + 2] ** 2)
            if vq < REST_V and wq < REST_W and aq < REST_A and wdq < REST_WD:
                changed = True
                xout[X.LANDED] = 1.0
                for k in range(3):
                    xout[X.VEL + k] = 0.0
                    xout[X.OMG + k] = 0.0
    if not touched:
        aux[AUX.TD_ON] = 0.0
    return changed


@kernel(inline="always")
def canister_rest(xout, aux, p, dt):
    """The canister's static friction latch: inside the friction cone and slow (flat ground: below 1 mm/s;
    on a bank: slow enough for the friction to stop it within two steps of ``dt``), on a slack cable.
    Returns whether it latched."""
    if xout[X.LREST] < 0.5 and aux[AUX.LOADGND] > 0.0:
        vh = math.sqrt(xout[X.LVEL] ** 2 + xout[X.LVEL + 1] ** 2)
        if aux[AUX.LOADFLAT] > 0.5:
            slow = vh < 1e-3
        else:
            slow = (p[P.M_SHELL] + p[P.RHO_W] * xout[X.FILL]) * aux[AUX.LOADVT] <= 2.0 * p[P.MU_GND] * aux[AUX.LOADGND] * dt
        if slow and aux[AUX.LOADFH] <= p[P.MU_GND] * aux[AUX.LOADGND] and xout[X.TAUT] < 0.5:
            xout[X.LREST] = 1.0
            xout[X.LVEL] = 0.0
            xout[X.LVEL + 1] = 0.0
            return True
    return False


@kernel
def snag_step(xout, aux, p, t):
    """An armed snag (``P.SNAG_F`` > 0: its breaking force) at the end of a step (time ``t``; ``aux``
    holds the derivatives there): it catches the canister where it is once the canister touches the
    ground or the bottom or is in the water (held from then on by the spring of
    :func:`physics.canister.snag_force`), and lets it go for good once the pull on it exceeds the
    breaking force (the snag disarms). Writes the plant's parameter vector (the snag's state) and the
    event registers; returns whether the state's derivatives changed. Called only with a snag armed."""
    if p[P.LOAD_FREE] > 0.5:
        return False
    if p[P.SNAG_ON] < 0.5:
        if aux[AUX.LOADGND] > 0.0 or aux[AUX.SUBFRAC] > 0.0:
            p[P.SNAG_ON] = 1.0
            for k in range(3):
                p[P.SNAG_X + k] = xout[X.LPOS + k]
            aux[AUX.SNAG_E] += 1.0
            return True
        return False
    pull = aux[AUX.SNAG_PULL]
    if pull > p[P.SNAG_F]:
        p[P.SNAG_ON] = 0.0
        p[P.SNAG_F] = 0.0
        aux[AUX.SNAG_N] += 1.0
        aux[AUX.SNAG_AT] = t
        aux[AUX.SNAG_PK] = pull
        return True
    return False


# ---- the event records ------------------------------------------------------------------------------

@kernel(inline="always")
def _record_snatch(aux, J, denom, p, xe_len):
    """Event registers of a rigid-cable snap: the impulse and its equivalent peak force, the catch of
    a cable of stiffness EA/L (L: ``xe_len``) acting on the pair's reduced mass, J sqrt(k denom), on top of the tension
    just after the snap (``aux`` then holds the derivatives there)."""
    aux[AUX.SN_N] += 1.0
    aux[AUX.SN_J] = J
    k = p[P.CABLE_EA] / xe_len if p[P.WINCH] > 0.5 else p[P.K_CABLE]
    aux[AUX.SN_F] = J * math.sqrt(k * denom) + max(aux[AUX.TENSION], 0.0)


@kernel(inline="always")
def _record_touchdown(aux, t, v_td, peak, p, was_landed):
    """Event registers of a ground contact at time t with vertical speed v_td (m/s, down positive) and
    ground force ``peak`` (N): a new landing after BOUNCE_T airborne, else a bounce of the last one
    (a quad that starts the step latched on the ground has not touched down)."""
    if aux[AUX.TD_ON] < 0.5 and not was_landed:
        if aux[AUX.TD_N] < 0.5 or t - aux[AUX.TD_LAST] > BOUNCE_T:
            aux[AUX.TD_N] += 1.0
            aux[AUX.TD_V] = v_td
            aux[AUX.TD_F] = peak
        else:
            aux[AUX.TD_V] = max(aux[AUX.TD_V], v_td)
    aux[AUX.TD_ON] = 1.0
    aux[AUX.TD_F] = max(aux[AUX.TD_F], peak)
    aux[AUX.TD_LAST] = t
    if aux[AUX.TD_V] > p[P.HARD_V] or aux[AUX.TD_F] > p[P.HARD_F]:
        aux[AUX.TD_HARD] = 1.0


@kernel(inline="always")
def record_step(aux, xout, p, t):
    """The event registers that follow the state at the end of a step (time ``t``; ``aux`` holds the
    derivatives there): the elastic cable's snatch is a taut episode whose peak is the largest tension
    in it (the rigid cable's are recorded at the snap); the frame in water ditches the quad."""
    if p[P.CABLE_ELASTIC] >= 0.5:
        T = aux[AUX.TENSION]
        if T > 0.0:
            if aux[AUX.EV_INIT] < 0.5:
                aux[AUX.SN_ON] = 1.0          # taut from the start: no snatch
            elif aux[AUX.SN_ON] < 0.5:
                aux[AUX.SN_N] += 1.0
                aux[AUX.SN_F] = T
                aux[AUX.SN_J] = 0.0
                aux[AUX.SN_ON] = 1.0
            elif T > aux[AUX.SN_F]:
                aux[AUX.SN_F] = T
        else:
            aux[AUX.SN_ON] = 0.0
    else:
        aux[AUX.SN_ON] = xout[X.TAUT]
    if aux[AUX.FRAME_SUB] > 0.0 and aux[AUX.DITCHED] < 0.5:
        aux[AUX.DITCHED] = 1.0
        aux[AUX.DITCH_T] = t
    aux[AUX.EV_INIT] = 1.0
