"""The chen2014 gear-pair model written out independently of gearcore, for the benchmark peers.

Everything here is derived from the model statement (docs/model.md §2–§7, preset chen2014):
no gearcore code is imported, so a peer that agrees with gearcore cross-validates it.

Dimensionless form: x = S/B, tau = wn t, x' = dx/dtau,
    x'' = F0 - 2 xi x' - phi(tau, x, x'),
    phi = k(tau) delta^n max(0, 1 + D delta_dot)    (negative on the back flank),
with the drive flank touching when x - b > 0 and the back flank when -x - b > 0.

`Params` holds the constants of one operating point; `params.array` packs them into one float64
vector for the compiled peers (layout `P_*` below). `PyModel` is the plain-Python right-hand
side, event functions and force a user writes first.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# --- preset chen2014 -------------------------------------------------------------------------
Z1 = 61
Z2 = 61
MODULE_M = 4e-3
ALPHA = math.radians(20.0)
ADDENDUM = 1.0
K0 = 9.9455e8          # N/m
ME = 4.1167            # kg
B_HALF = 0.7337e-3 / 2.0
XI = 0.07
NH = 10
TE_SHAFT = (-2.9003e-4, -8.4644e-4, 0.2553e-4, 0.1511e-4)   # orders 0..3, rad
TE_MESH = (7.9473e-6, 1.9474e-6, 1.5414e-6)                 # mesh orders 1..3, rad
HC_A, HC_P = 0.022, 0.36                                    # e(v) = 1 - a v^p, v in m/s

# --- layout of Params.array ------------------------------------------------------------------
P_OMEGA1 = 0      # shaft angle rate, rad per unit tau
P_Z1 = 1
P_F0 = 2
P_N = 3
P_XI2 = 4
P_RATE = 5        # B wn: dimensionless rate -> m/s
P_TESCALE = 6     # Rb1 / B
P_H0 = 7          # h0
P_HS = 8          # h1..h3 (shaft orders 1..3): 8, 9, 10
P_HM = 11         # h4..h6 (mesh orders 1..3): 11, 12, 13
P_KC = 14         # a_r cos(phi_r), r = 1..10: 14..23
P_KS = 24         # a_r sin(phi_r), r = 1..10: 24..33
P_TAU0 = 34       # start of the transient (negative)
P_TAUREC = 35     # length of the record (one revolution)
P_HCA = 36
P_HCP = 37
P_K0B = 38        # force scale k0 B, N
P_SMF = 39        # static mesh force T1 / Rb1, N
P_SIZE = 40


def contact_ratio() -> float:
    r = MODULE_M * Z1 / 2.0
    rb = r * math.cos(ALPHA)
    ra = r + ADDENDUM * MODULE_M
    return (2.0 * math.sqrt(ra * ra - rb * rb) - 2.0 * r * math.sin(ALPHA)) / (math.pi * MODULE_M * math.cos(ALPHA))


@dataclass(frozen=True)
class Params:
    rpm: float
    torque: float
    exponent: float
    array: np.ndarray

    @property
    def tau0(self) -> float:
        return float(self.array[P_TAU0])

    @property
    def tau_record(self) -> float:
        return float(self.array[P_TAUREC])

    @property
    def wn(self) -> float:
        return math.sqrt(K0 / ME)

    @property
    def mesh_periods(self) -> float:
        """Mesh periods integrated (transient + record)."""
        fm = Z1 * self.rpm / 60.0
        return (-self.tau0 + self.tau_record) / self.wn * fm


def make_params(rpm: float, torque: float, exponent: float = 1.5) -> Params:
    eps = contact_ratio()
    wn = math.sqrt(K0 / ME)
    rb1 = MODULE_M * Z1 * math.cos(ALPHA) / 2.0
    f1 = rpm / 60.0
    fm = Z1 * f1
    smf = torque / rb1
    p = np.zeros(P_SIZE)
    p[P_OMEGA1] = 2.0 * math.pi * f1 / wn
    p[P_Z1] = Z1
    p[P_F0] = smf / (K0 * B_HALF)
    p[P_N] = exponent
    p[P_XI2] = 2.0 * XI
    p[P_RATE] = B_HALF * wn
    p[P_TESCALE] = rb1 / B_HALF
    p[P_H0] = TE_SHAFT[0]
    p[P_HS:P_HS + 3] = TE_SHAFT[1:]
    p[P_HM:P_HM + 3] = TE_MESH
    for r in range(1, NH + 1):
        arg = 2.0 * math.pi * r * (eps - 1.0)
        a = math.sqrt(max(0.0, 2.0 - 2.0 * math.cos(arg))) / (math.pi * r * eps)
        ph = math.atan2(1.0 - math.cos(arg), math.sin(arg))
        p[P_KC + r - 1] = a * math.cos(ph)   # a cos(r th - ph) = a cos ph cos r th + a sin ph sin r th
        p[P_KS + r - 1] = a * math.sin(ph)
    t_tr = max(20.0 / (XI * wn), 2.0 / fm)
    p[P_TAU0] = -t_tr * wn
    p[P_TAUREC] = wn / f1
    p[P_HCA] = HC_A
    p[P_HCP] = HC_P
    p[P_K0B] = K0 * B_HALF
    p[P_SMF] = smf
    return Params(float(rpm), float(torque), float(exponent), p)


# --- plain Python: what a user writes first ------------------------------------------------------
class PyModel:
    """Right-hand side, events and force in plain Python (math module, Python floats)."""

    def __init__(self, params: Params):
        a = [float(v) for v in params.array]
        self.w1 = a[P_OMEGA1]
        self.z1 = int(a[P_Z1])
        self.F0 = a[P_F0]
        self.n = a[P_N]
        self.xi2 = a[P_XI2]
        self.rate = a[P_RATE]
        self.sc = a[P_TESCALE]
        self.h0 = a[P_H0]
        self.hs = a[P_HS:P_HS + 3]
        self.hm = a[P_HM:P_HM + 3]
        self.kc = a[P_KC:P_KC + NH]
        self.ks = a[P_KS:P_KS + NH]
        self.hca, self.hcp = a[P_HCA], a[P_HCP]
        self.k0b = a[P_K0B]
        self.smf = a[P_SMF]
        self.tau0 = a[P_TAU0]
        self.tau_record = a[P_TAUREC]
        self.nfev = 0

    def excitation(self, tau):
        """(k/k0, b, db/dtau) at tau."""
        th1 = self.w1 * tau
        thm = self.z1 * th1
        e = self.h0
        de = 0.0
        for i in range(3):
            e += self.hs[i] * math.sin((i + 1) * th1)
            de += (i + 1) * self.w1 * self.hs[i] * math.cos((i + 1) * th1)
            e += self.hm[i] * math.sin((i + 1) * thm)
            de += (i + 1) * self.z1 * self.w1 * self.hm[i] * math.cos((i + 1) * thm)
        k = 1.0
        for r in range(NH):
            k += self.kc[r] * math.cos((r + 1) * thm) + self.ks[r] * math.sin((r + 1) * thm)
        return k, 1.0 + self.sc * e, self.sc * de

    def force(self, tau, x, v):
        """Contact force phi = DMF/(k0 B), signed (back flank negative)."""
        k, b, db = self.excitation(tau)
        if x - b > 0.0:
            delta, r, sign = x - b, v - db, 1.0
        elif -x - b > 0.0:
            delta, r, sign = -x - b, -v - db, -1.0
        else:
            return 0.0
        vm = abs(r) * self.rate
        if vm > 0.0:
            e = 1.0 - self.hca * vm ** self.hcp
            q = 2.0 * e - 1.0
            h = 6.0 * (1.0 - e) / (q * q + 3.0)
            dp = h if r > 0 else -h
        else:
            dp = 0.0
        return sign * k * delta ** self.n * max(0.0, 1.0 + dp)

    def rhs(self, tau, y):
        self.nfev += 1
        x, v = y[0], y[1]
        return [v, self.F0 - self.xi2 * v - self.force(tau, x, v)]

    def static_state(self, tau):
        k, b, db = self.excitation(tau)
        return [b + (self.F0 / k) ** (1.0 / self.n), db]

    # event functions g(tau, y): drive boundary x - b, back boundary x + b,
    # drive penetration rate x' - b', minus the back penetration rate x' + b'
    def g_drive(self, tau, y):
        return y[0] - self.excitation(tau)[1]

    def g_back(self, tau, y):
        return y[0] + self.excitation(tau)[1]

    def g_rate_drive(self, tau, y):
        return y[1] - self.excitation(tau)[2]

    def g_rate_back(self, tau, y):
        return y[1] + self.excitation(tau)[2]


def golden_max(f, a: float, b: float, tol: float = 1e-13, iters: int = 80):
    """Maximum of f on [a, b] by golden-section search: (t, f(t))."""
    gr = 0.5 * (math.sqrt(5.0) - 1.0)
    c, d = b - gr * (b - a), a + gr * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iters):
        if b - a <= tol * max(1.0, abs(a)):
            break
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - gr * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + gr * (b - a)
            fd = f(d)
    return (c, fc) if fc > fd else (d, fd)


def refine_max(force_at, intervals, scan: int = 8):
    """The maximum of a continuous force over candidate intervals [(ta, tb), ...]:
    an equispaced scan of each, then golden-section search around the best scan point."""
    best_t, best_f = 0.0, -1.0
    for ta, tb in intervals:
        ts = [ta + (tb - ta) * j / scan for j in range(scan + 1)]
        fs = [force_at(t) for t in ts]
        j = max(range(scan + 1), key=fs.__getitem__)
        lo, hi = ts[max(0, j - 1)], ts[min(scan, j + 1)]
        t, f = golden_max(force_at, lo, hi)
        if fs[j] > f:
            t, f = ts[j], fs[j]
        if f > best_f:
            best_t, best_f = t, f
    return best_t, best_f
