"""Scalar (plain-Python float) kernels of the plant, generated once per plant.

Why: every array in the model is tiny (6 legs, 24-54 states).  A numpy call costs
~0.6-2 us on such arrays whatever it computes, a CPython float operation on locals
~20 ns, so the right-hand side written as straight-line float code over local
variables (six legs unrolled, geometry and parameters baked in as literals, 6x6
Cholesky unrolled) is several times cheaper than the fused numpy version in
:meth:`HexapodPlant._rhs` it reproduces term by term (the test-suite checks
the two, and ``step`` against the numpy integrator ``_step_ref``, on random states
and runs with every model option on).

:func:`build` generates and compiles, for one plant configuration:

* ``rhs(t, y, prm) -> (dy, L, ext)``: ``dy`` the state derivative (list), ``L`` the
  12 pressure diagonals of ``dP'/dP`` (orifice slope + leakage; kept at an active
  pressure limit) used by the integrating factor, ``ext = (q, qd, Fd, d)`` per-leg
  leg lengths, rates, load-cell forces and external loads.
* ``period(t, y, prm, h, n, cache, te) -> (y, cache)``: ``n`` integrating-factor
  (Lawson) RK4 sub-steps of size ``h`` (algorithm: :meth:`HexapodPlant.step`), the
  right-hand side inlined in each stage, everything in local variables; pressures
  clamped to ``[P_min, P_relief]`` after each sub-step.  ``cache`` (or None) is the
  valve-independent part of the right-hand side at ``(t, y)`` (``X'``, ``X''``, x_L,
  q', q, F_d, d per leg) as returned by the previous call at its end time ``te``:
  the first stage then only evaluates the valve/pressure part (first-same-as-last).

``prm`` are the per-period valve inputs: ``k_q k_a u_i`` (ideal valve, the flow gain
times the held spool position) or ``k_a u_i`` (second-order valve, the spool
reference).  Generated source is kept as ``.source`` on the returned object.
"""
from __future__ import annotations

import math



def _f(x: float) -> str:
    """Exact float literal."""
    return repr(float(x))


def _mech(c, stage_t: str, want_ext: bool):
    """Kinematics, leg forces, rigid body: d0..d11, q/qd/xl/qb0..5, J, (Fd0..5); no valve input."""
    o = []
    e = o.append
    # ---- rigid body (DESIGN.md: ZYX Euler, R = Rz Ry Rx)
    e("ca = cos(s3); sa = sin(s3); cb = cos(s4); sb = sin(s4); cc = cos(s5); sc = sin(s5)")
    e("r00 = cc * cb; r01 = cc * sb * sa - sc * ca; r02 = cc * sb * ca + sc * sa")
    e("r10 = sc * cb; r11 = sc * sb * sa + cc * ca; r12 = sc * sb * ca - cc * sa")
    e("r20 = -sb; r21 = cb * sa; r22 = cb * ca")
    e("wbx = s9 - sb * s11; wby = ca * s10 + sa * cb * s11; wbz = -sa * s10 + ca * cb * s11")
    e("wdx = -cb * s10 * s11")
    e("wdy = -sa * s9 * s10 + (ca * cb * s9 - sa * sb * s10) * s11")
    e("wdz = -ca * s9 * s10 + (-sa * cb * s9 - ca * sb * s10) * s11")
    I1, I2, I3 = c["Ib"]
    e(f"tx = {_f(I1)} * wdx + {_f(I3 - I2)} * wby * wbz")
    e(f"ty = {_f(I2)} * wdy + {_f(I1 - I3)} * wbz * wbx")
    e(f"tz = {_f(I3)} * wdz + {_f(I2 - I1)} * wbx * wby")
    e("w0 = r00 * wbx + r01 * wby + r02 * wbz; w1 = r10 * wbx + r11 * wby + r12 * wbz; "
      "w2 = r20 * wbx + r21 * wby + r22 * wbz")
    e("a0 = r00 * wdx + r01 * wdy + r02 * wdz; a1 = r10 * wdx + r11 * wdy + r12 * wdz; "
      "a2 = r20 * wdx + r21 * wdy + r22 * wdz")
    e("u0 = cc * cb; u1 = sc * cb")      # W1 = Rz Ry e_x = [u0, u1, -sb], W2 = [-sc, cc, 0], W3 = e_z
    A, B, q0 = c["A"], c["B"], c["q0"]
    mp = c["mp"]
    for i in range(6):
        bx, by, bz = B[i]

        def rot(r0, r1, r2):
            terms = [f"{r} * {_f(v)}" for r, v in ((r0, bx), (r1, by), (r2, bz)) if v != 0.0]
            return " + ".join(terms) if terms else "0.0"
        ax, ay, az = A[i]
        e(f"rx = {rot('r00', 'r01', 'r02')}; ry = {rot('r10', 'r11', 'r12')}; rz = {rot('r20', 'r21', 'r22')}")
        def off(v):
            return f" - {_f(v)}" if v != 0.0 else ""
        e(f"lx = s0 + rx{off(ax)}; ly = s1 + ry{off(ay)}; lz = s2 + rz{off(az)}")
        e("vx = w1 * rz - w2 * ry; vy = w2 * rx - w0 * rz; vz = w0 * ry - w1 * rx")       # w x r
        e("ldx = s6 + vx; ldy = s7 + vy; ldz = s8 + vz")
        e("cx = ry * lz - rz * ly; cy = rz * lx - rx * lz; cz = rx * ly - ry * lx")     # r x l
        e(f"q{i} = sqrt(lx * lx + ly * ly + lz * lz); iq = 1.0 / q{i}")
        e(f"qd{i} = (lx * ldx + ly * ldy + lz * ldz) * iq")
        # l . l''(X''=0) = l . (alpha x r + w x (w x r)) = alpha . (r x l) + w . ((w x r) x l)
        e(f"qb{i} = (a0 * cx + a1 * cy + a2 * cz + w0 * (vy * lz - vz * ly) + w1 * (vz * lx - vx * lz) "
          f"+ w2 * (vx * ly - vy * lx) + ldx * ldx + ldy * ldy + ldz * ldz - qd{i} * qd{i}) * iq")
        e(f"J{i}0 = lx * iq; J{i}1 = ly * iq; J{i}2 = lz * iq; J{i}3 = (u0 * cx + u1 * cy - sb * cz) * iq; "
          f"J{i}4 = (cc * cy - sc * cx) * iq; J{i}5 = cz * iq")
    # ---- external load
    if c["dist"] == "jac":
        e(f"dl0, dl1, dl2, dl3, dl4, dl5 = DIST({stage_t}, ("
          + ", ".join(f"J{i}{k}" for i in range(6) for k in range(6)) + "))")
    elif c["dist"] == "t":
        e(f"dl0, dl1, dl2, dl3, dl4, dl5 = DIST({stage_t})")
    # ---- leg forces (independent of the valve input)
    A1, A2, L = c["A1"], c["A2"], c["L"]
    for i in range(6):
        P1, P2 = f"s{12 + i}", f"s{18 + i}"
        e(f"xl{i} = q{i} - {_f(q0[i])}")
        fr = f"{_f(A1)} * {P1} - {_f(A2)} * {P2}"
        if c["visc"] > 0:
            fr += f" - {_f(c['visc'])} * qd{i}"
        if c["coul"] > 0:
            fr += f" - {_f(c['coul'])} * tanh(qd{i} * {_f(c['ivc'])})"
        e(f"F{i} = {fr}")
        e(f"if xl{i} < 0.0:")
        e(f"    fs = {_f(-c['ks'])} * xl{i} - {_f(c['cs'])} * qd{i}")
        e(f"    if fs > 0.0: F{i} += fs")
        e(f"elif xl{i} > {_f(L)}:")
        e(f"    fs = {_f(c['ks'])} * (xl{i} - {_f(L)}) + {_f(c['cs'])} * qd{i}")
        e(f"    if fs > 0.0: F{i} -= fs")
        e(f"f{i} = F{i} - {_f(mp)} * qb{i}" + (f" - dl{i}" if c["dist"] else ""))
    # ---- rigid body: (M + m J^T J) X'' = J^T f - V X' - G, Cholesky
    mg = c["mass"] * c["g"]
    gen = ["0.0", "0.0", _f(-mg), "-tx", "-(ca * ty - sa * tz)", "sb * tx - sa * cb * ty - ca * cb * tz"]
    for k in range(6):
        e(f"hv{k} = " + " + ".join(f"J{i}{k} * f{i}" for i in range(6)) + f" + {gen[k]}")
    Mextra = {(0, 0): _f(c["mass"]), (1, 1): _f(c["mass"]), (2, 2): _f(c["mass"]), (3, 3): _f(I1),
              (5, 3): f"{_f(-I1)} * sb", (4, 4): f"{_f(I2)} * ca * ca + {_f(I3)} * sa * sa",
              (5, 4): f"{_f(I2 - I3)} * ca * sa * cb",
              (5, 5): f"{_f(I1)} * sb * sb + ({_f(I2)} * sa * sa + {_f(I3)} * ca * ca) * cb * cb"}
    for k in range(6):
        for l in range(k + 1):
            s = f"{_f(mp)} * (" + " + ".join(f"J{i}{k} * J{i}{l}" for i in range(6)) + ")"
            if (k, l) in Mextra:
                s += " + " + Mextra[(k, l)]
            e(f"M{k}{l} = {s}")
    # Cholesky M = C C^T (lower), C_kl in place of M_kl, ic_k = 1 / C_kk
    for j in range(6):
        s = f"M{j}{j}" + "".join(f" - M{j}{k} * M{j}{k}" for k in range(j))
        e(f"ic{j} = 1.0 / sqrt({s})")
        for i in range(j + 1, 6):
            s = f"M{i}{j}" + "".join(f" - M{i}{k} * M{j}{k}" for k in range(j))
            e(f"M{i}{j} = ({s}) * ic{j}")
    for i in range(6):
        s = f"hv{i}" + "".join(f" - M{i}{k} * hv{k}" for k in range(i))
        e(f"hv{i} = ({s}) * ic{i}")
    for i in reversed(range(6)):
        s = f"hv{i}" + "".join(f" - M{k}{i} * d{6 + k}" for k in range(i + 1, 6))
        e(f"d{6 + i} = ({s}) * ic{i}")
    for k in range(6):
        e(f"d{k} = s{6 + k}")
    if want_ext:
        for i in range(6):
            e(f"Fd{i} = F{i} - {_f(mp)} * (" + " + ".join(f"J{i}{k} * d{6 + k}" for k in range(6)) + f" + qb{i})")
    return o


def _hyd(c, want_L: bool):
    """Valve-input dependent part: pressure rates d12..d23 (and L0..L11), spool, flow integrals.

    Needs the state s*, the valve inputs k0..k5 and xl0..5, qd0..5 from :func:`_mech`."""
    o = []
    e = o.append
    A1, A2 = c["A1"], c["A2"]
    for i in range(6):
        P1, P2 = f"s{12 + i}", f"s{18 + i}"
        if c["valve2"]:
            e(f"kx = {_f(c['kq'])} * s{24 + i}")
        else:
            e(f"kx = k{i}")
        e("if kx >= 0.0:")
        e(f"    dA = {_f(c['Ps'])} - {P1}; dB = {P2} - {_f(c['Pr'])}")
        e("else:")
        e(f"    dA = {P1} - {_f(c['Pr'])}; dB = {_f(c['Ps'])} - {P2}")
        for nm in ("A", "B"):
            e(f"if d{nm} >= {_f(c['dpreg'])}:")
            e(f"    z{nm} = sqrt(d{nm})")
            if want_L:
                e(f"    g{nm} = 0.5 / z{nm}")
            e(f"elif d{nm} <= {_f(-c['dpreg'])}:")
            e(f"    z{nm} = -sqrt(-d{nm})")
            if want_L:
                e(f"    g{nm} = -0.5 / z{nm}")
            e("else:")
            e(f"    rr = d{nm} * {_f(1.0 / c['dpreg'])}; z{nm} = {_f(c['sqreg'] * 0.25)} * rr * (5.0 - rr * rr)")
            if want_L:
                e(f"    g{nm} = {_f(0.25 / c['sqreg'])} * (5.0 - 3.0 * rr * rr)")
        e(f"Q1_{i} = kx * zA; Q2_{i} = kx * zB")
        e(f"b1 = {_f(c['beta'])} / ({_f(c['V10'])} + {_f(A1)} * xl{i}); "
          f"b2 = {_f(c['beta'])} / ({_f(c['V2L'])} - {_f(A2)} * xl{i})")
        if c["leak"]:
            e(f"lk{i} = {_f(c['Ct'])} * ({P1} - {P2})")
            e(f"d{12 + i} = (Q1_{i} - {_f(A1)} * qd{i} - lk{i}) * b1; "
              f"d{18 + i} = ({_f(A2)} * qd{i} - Q2_{i} + lk{i}) * b2")
        else:
            e(f"d{12 + i} = (Q1_{i} - {_f(A1)} * qd{i}) * b1; d{18 + i} = ({_f(A2)} * qd{i} - Q2_{i}) * b2")
        if want_L:
            ak = "(kx if kx >= 0.0 else -kx)"
            ct = f" + {_f(c['Ct'])}" if c["leak"] else ""
            e(f"L{i} = -({ak} * gA{ct}) * b1; L{6 + i} = -({ak} * gB{ct}) * b2")
        for j, P in ((12 + i, P1), (18 + i, P2)):
            e(f"if ({P} <= {_f(c['Pmin'])} and d{j} < 0.0) or ({P} >= {_f(c['Prel'])} and d{j} > 0.0):")
            e(f"    d{j} = 0.0")   # L is kept (see the plant module docstring)
    if c["valve2"]:
        wv, z2 = c["wv"], c["2zeta"]
        for i in range(6):
            e(f"d{24 + i} = s{30 + i}; d{30 + i} = {_f(wv)} * ({_f(wv)} * (k{i} - s{24 + i}) - {_f(z2)} * s{30 + i})")
    if c["flows"]:
        j = c["n_state"]
        for i in range(6):
            e(f"d{j + i} = Q1_{i}; d{j + 6 + i} = Q2_{i}; d{j + 12 + i} = " + (f"lk{i}" if c["leak"] else "0.0"))
    return o


def _body(c, stage_t: str, want_L: bool, want_ext: bool):
    """Whole right-hand side: inputs s0..s{N-1}, k0..k5; outputs d0..d{N-1} (+ L0..L11, Fd0..5)."""
    return _mech(c, stage_t, want_ext) + _hyd(c, want_L)


_CODE_CACHE: dict = {}


def build(c: dict):
    """Kernels for the constants ``c`` (see ``HexapodPlant._build_fast``).

    Generation + compilation takes ~40 ms; the code object is cached per configuration (the
    per-plant disturbance callable ``DIST`` is bound at exec time), so plants built again with
    the same parameters (optimization loops, tests) cost ~0.1 ms."""
    key = tuple(sorted((k, repr(v)) for k, v in c.items() if k != "DIST"))
    hit = _CODE_CACHE.get(key)
    if hit is None:
        source = _generate(c)
        hit = (compile(source, "<hexapod_plant.fastrhs>", "exec"), source)
        if len(_CODE_CACHE) >= 64:
            _CODE_CACHE.pop(next(iter(_CODE_CACHE)))
        _CODE_CACHE[key] = hit
    code, source = hit
    ns = {"sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "exp": math.exp, "tanh": math.tanh,
          "DIST": c.get("DIST")}
    exec(code, ns)

    class Kernels:
        pass
    k = Kernels()
    k.rhs, k.period, k.source = ns["rhs"], ns["period"], source
    return k


def _generate(c: dict) -> str:
    """Source of ``rhs`` and ``period`` for the constants ``c``."""
    N = c["n_total"]
    sv = ", ".join(f"s{j}" for j in range(N))
    yv = ", ".join(f"y{j}" for j in range(N))
    dv = ", ".join(f"d{j}" for j in range(N))
    kv = ", ".join(f"k{i}" for i in range(6))
    # end-of-period cache (FSAL): the valve-independent part of the first stage of the next period
    cv = ", ".join([f"d{j}" for j in range(12)] + [f"{v}{i}" for v in ("xl", "qd", "q", "Fd") for i in range(6)]
                   + ([f"dl{i}" for i in range(6)] if c["dist"] else []))
    src = []
    w = src.append
    ind = "    "
    # -- rhs
    w("def rhs(t, y, prm):")
    w(f"{ind}{sv}, = y")
    w(f"{ind}{kv}, = prm")
    for ln in _body(c, "t", True, True):
        w(ind + ln)
    w(f"{ind}return [{dv}], [" + ", ".join(f"L{j}" for j in range(12)) + "], ("
      + ", ".join("[" + ", ".join(f"{v}{i}" for i in range(6)) + "]" for v in ("q", "qd", "Fd"))
      + ", " + ("[" + ", ".join(f"dl{i}" for i in range(6)) + "]" if c["dist"] else "[0.0] * 6") + ")")
    w("")
    # -- period: n Lawson-RK4 sub-steps
    P = range(12, 24)
    w("def period(t, y, prm, h, n, cache, te):")
    w(f"{ind}{yv}, = y")
    w(f"{ind}{kv}, = prm")
    w(f"{ind}h2 = 0.5 * h; h6 = h / 6.0")
    w(f"{ind}for it in range(n):")
    i2 = ind * 2
    w(f"{i2}ti = t + it * h")
    # stage 1
    for j in range(N):
        w(f"{i2}s{j} = y{j}")
    w(f"{i2}if it == 0 and cache is not None:")
    w(f"{i2}{ind}{cv}, = cache")
    w(f"{i2}else:")
    for ln in _mech(c, "ti", False):
        w(i2 + ind + ln)
    for ln in _hyd(c, True):
        w(i2 + ln)
    for j in range(N):
        if j in P:
            m = j - 12
            w(f"{i2}e{j} = exp(h2 * L{m}); k{j}_1 = d{j}; z = h2 * d{j} * e{j}; s{j} = y{j} + z; Lz{j} = L{m} * z")
        else:
            w(f"{i2}k{j}_1 = d{j}; s{j} = y{j} + h2 * d{j}")
    # stage 2
    for ln in _body(c, "ti + h2", False, False):
        w(i2 + ln)
    for j in range(N):
        if j in P:
            m = j - 12
            w(f"{i2}n2 = d{j} - Lz{j}; k{j}_2 = n2; z = h2 * n2; s{j} = y{j} + z; Lz{j} = L{m} * z")
        else:
            w(f"{i2}k{j}_2 = d{j}; s{j} = y{j} + h2 * d{j}")
    # stage 3
    for ln in _body(c, "ti + h2", False, False):
        w(i2 + ln)
    for j in range(N):
        if j in P:
            m = j - 12
            w(f"{i2}n3 = d{j} - Lz{j}; k{j}_3 = n3; z = h * n3 * e{j}; s{j} = y{j} + z; Lz{j} = L{m} * z")
        else:
            w(f"{i2}k{j}_3 = d{j}; s{j} = y{j} + h * d{j}")
    # stage 4 and update
    for ln in _body(c, "ti + h", False, False):
        w(i2 + ln)
    pmin, prel = _f(c["Pmin"]), _f(c["Prel"])
    for j in range(N):
        if j in P:
            w(f"{i2}y{j} += h6 * (e{j} * e{j} * k{j}_1 + 2.0 * e{j} * (k{j}_2 + k{j}_3) + d{j} - Lz{j})")
            w(f"{i2}if y{j} < {pmin}: y{j} = {pmin}")
            w(f"{i2}elif y{j} > {prel}: y{j} = {prel}")
        else:
            w(f"{i2}y{j} += h6 * (k{j}_1 + 2.0 * (k{j}_2 + k{j}_3) + d{j})")
    # valve-independent part at the end state: measurement (q, Fd) and the next period's first stage
    for j in range(N):
        w(f"{ind}s{j} = y{j}")
    for ln in _mech(c, "te", True):
        w(ind + ln)
    w(f"{ind}return [{yv}], ({cv},)")
    return "\n".join(src) + "\n"
