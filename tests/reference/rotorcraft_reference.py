#!/usr/bin/env python3
"""
Independent reference computation: several rotors with rigid articulated (flap + lag)
blades on one rigid support ("body"), in vacuum (no aerodynamics, no gravity).
Linearized Lagrangian equations about the zero state and their Floquet multipliers over
the common period of all rotors.

Run:   python3 rotorcraft_reference.py [tol] [--body-reference] > rotorcraft_reference.txt
       (needs numpy, scipy, sympy; tol = target relative RK4(N)-vs-RK4(2N) agreement of
        the monodromy matrix, default 1e-11; about 2-3 minutes.  --body-reference adds a
        comparison of a single-rotor case with body_reference.py of this directory, which
        must then be importable; about 1 more minute)

Units (nondimensional)
  length R (rotor 1's radius), time psi = Omega t (Omega = rotor 1's |speed|), ' = d/dpsi,
  mass m_b (one blade of rotor 1); energies in m_b R^2 Omega^2.

Conventions
  Body axes X aft, Y starboard, Z up.  Body dofs (each optional): x, y (translation along
  X, Y), roll phi, pitch theta (rotations about X, Y through the pivot at the origin).
  R_B = R_x(phi) R_y(theta) (exact).  Support alone: T = 1/2 M x'^2 (etc.), spring
  1/2 M w^2 x^2, Rayleigh 1/2 (2 zeta w M) x'^2; same pattern for y, phi (I), theta (I).

  Rotor r: Q_r blades, signed speed s_r (rational; sigma_r = |s_r|), hub p_r, shaft n_r,
  radius ratio rho_r, blade-mass ratio kappa_r, hinge offset e_r (of R_r), rotating flap
  and lag frequencies P_r, W_r (per rev of sigma_r Omega), hinge dampers eta_beta, eta_zeta.
  a_r = normalised projection of body +X onto the disk plane (body +Z if n_r = +-X),
  b_r = n_r x a_r, C_r = [a_r, sgn(s_r) b_r, n_r] (columns).  Own azimuth of blade q:
  psi_rq = sigma_r psi + 2 pi (q-1)/Q_r.  Blade element at rho (0 <= rho <= 1-e_r, in R_r)
     own  = R_z(psi_rq) (e_r x^ + rho u),  u = (cb cz, -cb sz, sb)
     P    = (x, y, 0) + R_B [ p_r + rho_r C_r own ]             (ground axes, in R)
  beta positive toward +n_r, zeta positive against the sense of rotation.  Uniform rod of
  mass kappa_r from hinge to tip, so with L = 1-e_r, V0 = d/dpsi(hinge), V1 = d/dpsi(dP/drho):
     T_blade = kappa_r/2 (V0.V0 + L V0.V1 + L^2/3 V1.V1).
  Root springs (docs/rotor-model.md s3): eps = 1.5 e/(1-e), I_b = blade inertia about its
  hinge = kappa_r rho_r^2 (1-e_r)^2/3 (in m_b R^2; the uniform rod's m l^2/3),
     V_blade = 1/2 I_b sigma_r^2 [ (P^2 - 1 - eps) beta^2 + (W^2 - eps) zeta^2 ]
     D_blade = 1/2 I_b sigma_r [ eta_beta beta'^2 + eta_zeta zeta'^2 ]     (psi time)
  so that on a fixed hub, in own time tau = sigma_r psi, beta_tt + eta beta_t + P^2 beta = 0
  and zeta_tt + eta zeta_t + W^2 zeta = 0 (checked below).  (A brief for this script wrote
  I_b = kappa m_b R_r^2 (1-e)^3/3; that is not the hinge inertia of the rod and would break
  this fixed-hub check, so the rod's (1-e)^2/3, as in docs/rotor-body.md s1, is used.)
  Output: multipliers sorted by (real part rounded to 10 decimals, imaginary part).

Method
  1. sympy, once, for ONE blade of a GENERIC rotor (symbolic C (9 entries), p, rho_r, e,
     sigma, phase): exact kinematics; V0, V1 and their first and second derivatives with
     respect to the 12 local variables w = (beta, zeta, x, y, phi, theta, and rates) at
     w = 0; gradient g and Hessian H of T_blade at 0 (the exact second-order expansion).
     Lagrange's equations of the quadratic Lagrangian (psi explicit):
        A q'' + (A' + B - B^T) q' + (B' - H_qq) q + (g_d' - g_q) = 0,
     A = d2T/dqd dqd, B = d2T/dqd dq.  The constant term must vanish summed over each
     rotor's blades (zero state is an equilibrium; checked numerically).
  2. Per rotor: the per-blade coefficient matrices are trigonometric polynomials of degree
     2 in the own azimuth; their Fourier coefficients (harmonics 0..4, checked that 3, 4 are
     zero) are computed from the lambdified sympy result, and every blade of the rotor
     reuses them with its phase.  Assembly: blade-major (beta, zeta) per blade, rotor by
     rotor, then the present body dofs in the order x, y, phi, theta; state (q, q').
  3. Common period T_c = 2 pi lcm(b_r) / gcd(|a_r|), s_r = a_r/b_r in lowest terms.
     Monodromy over T_c by classical RK4 (matrix ODE, the step matrices multiplied in a
     tree; N steps, doubled until ||Phi_N - Phi_2N||_max / ||Phi||_max < tol or until the
     difference stops shrinking (round-off floor); the 2N result is used), cross-checked
     with scipy DOP853 (rtol 1e-13, atol 1e-15).  Liouville: det Phi vs exp(int tr S).
     Multipliers are matched between runs by an optimal assignment (linear_sum_assignment).
  4. Checks: each case with the body dofs removed vs the union of every blade's fixed-hub
     exponents sigma_r * roots(l^2 + eta l + P^2) (flap) and (W) (lag), mapped to T_c;
     a case with a physically identical tail rotor described with n -> -n, s -> -s.
"""
import sys
import time
import math
from fractions import Fraction
import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import linear_sum_assignment

np.set_printoptions(linewidth=160)

# =====================================================================================
# 1. Symbolic derivation for one blade of a generic rotor
# =====================================================================================
b, z, X, Y, ph, th = sp.symbols('beta zeta x y phi theta', real=True)
bd, zd, Xd, Yd, phd, thd = sp.symbols('betad zetad xd yd phid thetad', real=True)
psi, ph0, sig, e, rr = sp.symbols('psi ph0 sigma e rho_r', real=True)
Csym = sp.Matrix(3, 3, sp.symbols('c11 c12 c13 c21 c22 c23 c31 c32 c33', real=True))
psym = sp.Matrix(sp.symbols('p1 p2 p3', real=True))
QS = [b, z, X, Y, ph, th]
QDS = [bd, zd, Xd, Yd, phd, thd]
WV = QS + QDS
NL = 6
PARAMS = [psi, ph0, sig, e, rr] + list(Csym) + list(psym)


def Rx(a):
    return sp.Matrix([[1, 0, 0], [0, sp.cos(a), -sp.sin(a)], [0, sp.sin(a), sp.cos(a)]])


def Ry(a):
    return sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])


def Rz(a):
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


def derive_blade():
    """Per-blade (mass 1, i.e. per kappa_r) linear EOM pieces: A, G, K, f (6x6, 6x6, 6x6, 6)."""
    psr = sig * psi + ph0
    RB = Rx(ph) * Ry(th)
    u = sp.Matrix([sp.cos(b) * sp.cos(z), -sp.cos(b) * sp.sin(z), sp.sin(b)])
    P0 = sp.Matrix([X, Y, 0]) + RB * (psym + rr * Csym * Rz(psr) * sp.Matrix([e, 0, 0]))
    P1 = RB * (rr * Csym * Rz(psr) * u)

    def ddpsi(vec):
        out = vec.diff(psi)
        for qi, qdi in zip(QS, QDS):
            out += vec.diff(qi) * qdi
        return out

    Vs = [ddpsi(P0), ddpsi(P1)]
    zero = {v: 0 for v in WV}
    n = len(WV)
    # value, first and second derivatives at w = 0 of the two velocity vectors
    V_0 = [V.subs(zero) for V in Vs]
    V_1 = [[V.diff(w).subs(zero) for w in WV] for V in Vs]
    V_2 = [[[None] * n for _ in range(n)] for _ in Vs]
    for a, V in enumerate(Vs):
        for i in range(n):
            dVi = V.diff(WV[i])
            for j in range(i, n):
                V_2[a][i][j] = V_2[a][j][i] = dVi.diff(WV[j]).subs(zero)
    L = 1 - e
    Wm = [[1, L / 2], [L / 2, L**2 / 3]]      # T = 1/2 sum_ab W_ab Va.Vb  (per unit blade mass)
    g = [sp.expand(sum(Wm[a][c] * V_0[a].dot(V_1[c][i]) for a in range(2) for c in range(2)))
         for i in range(n)]
    H = sp.zeros(n, n)
    for i in range(n):
        for j in range(i, n):
            H[i, j] = H[j, i] = sp.expand(sum(Wm[a][c] * (V_1[a][j].dot(V_1[c][i]) + V_0[a].dot(V_2[c][i][j]))
                                              for a in range(2) for c in range(2)))
    A = H[NL:, NL:]
    B = H[NL:, :NL]
    Hqq = H[:NL, :NL]
    gd = sp.Matrix(g[NL:])
    gq = sp.Matrix(g[:NL])
    G = A.diff(psi) + B - B.T
    K = B.diff(psi) - Hqq
    f = gd.diff(psi) - gq
    return A, G, K, f


class BladeFuns:
    def __init__(self):
        A, G, K, f = derive_blade()
        self.sym = (A, G, K, f)
        exprs = list(A) + list(G) + list(K) + list(f)
        self.fun = sp.lambdify(PARAMS, exprs, 'numpy', cse=True)

    def eval(self, psr_arr, sigv, ev, rhov, C, p):
        """Per-blade (unit mass) A, G, K (npts,6,6) and f (npts,6) at own azimuths psr_arr."""
        psr_arr = np.asarray(psr_arr, float)
        vals = self.fun(np.zeros_like(psr_arr), psr_arr, sigv, ev, rhov, *C.ravel(), *p)
        arr = np.array([np.broadcast_to(np.asarray(v, float), psr_arr.shape) for v in vals])
        arr = np.moveaxis(arr, 0, -1)
        A = arr[..., 0:36].reshape(-1, 6, 6)
        G = arr[..., 36:72].reshape(-1, 6, 6)
        K = arr[..., 72:108].reshape(-1, 6, 6)
        f = arr[..., 108:114].reshape(-1, 6)
        return A, G, K, f


# =====================================================================================
# 2. Cases, rotor frames, assembly
# =====================================================================================
BLADES = {
    'A': dict(e=0.05, P=1.05, W=0.30, etab=0.02, etaz=0.03),
    'B': dict(e=0.04, P=1.10, W=0.35, etab=0.00, etaz=0.05),
    'C': dict(e=0.06, P=1.08, W=0.45, etab=0.01, etaz=0.04),
}
BODY_X = {'x': (40., 0.55, 0.02), 'y': (30., 0.7, 0.03)}
BODY_XRP = dict(BODY_X, phi=(150., 0.45, 0.02), theta=(400., 0.35, 0.01))
BODY_DOFS = ['x', 'y', 'phi', 'theta']
LOCAL_BODY = {'x': 2, 'y': 3, 'phi': 4, 'theta': 5}


def rotor(Q, s, p, n, rho, kappa, blades):
    return dict(Q=Q, s=Fraction(s), p=np.array(p, float), n=np.array(n, float), rho=rho,
                kappa=kappa, **BLADES[blades], blades=blades)


def make_cases():
    c = []
    r1 = rotor(3, 1, (0, 0, 0.1), (0, 0, 1), 1.0, 1.0, 'A')
    r2 = rotor(3, -1, (0, 0, -0.1), (0, 0, 1), 0.9, 0.8, 'B')
    c.append(dict(name='coaxial_xy', rotors=[r1, r2], body=BODY_X))
    c.append(dict(name='coaxial_xrp', rotors=[r1, r2], body=BODY_XRP))
    m = rotor(4, 1, (0, 0, 0.2), (0, 0, 1), 1.0, 1.0, 'A')
    t3 = rotor(2, Fraction(9, 2), (1.2, 0, 0.1), (0, 1, 0), 0.2, 0.05, 'C')
    t4 = rotor(2, Fraction(-9, 2), (1.2, 0, 0.1), (0, -1, 0), 0.2, 0.05, 'C')
    c.append(dict(name='main_tail_xy', rotors=[m, t3], body=BODY_X))
    c.append(dict(name='main_tail_xrp', rotors=[m, t4], body=BODY_XRP))
    f1 = rotor(3, 1, (-0.9, 0, 0.1), (0, 0, 1), 1.0, 1.0, 'A')
    f2 = rotor(3, -1, (0.9, 0, 0.25), (math.sin(0.1), 0, math.cos(0.1)), 1.0, 1.0, 'B')
    c.append(dict(name='tandem_xrp', rotors=[f1, f2], body=BODY_XRP))
    k1 = rotor(3, 1, (0, 0, 0.15), (0, 0, 1), 1.0, 1.0, 'A')
    k2 = rotor(2, Fraction(3, 2), (0.3, 0.2, -0.1), (0, 0, 1), 0.6, 0.4, 'C')
    c.append(dict(name='k6_xrp', rotors=[k1, k2], body=BODY_XRP))
    return c


def rotor_frame(n):
    n = n / np.linalg.norm(n)
    Xb = np.array([1.0, 0, 0])
    a = Xb - Xb.dot(n) * n
    if np.linalg.norm(a) < 1e-12:
        Zb = np.array([0, 0, 1.0])
        a = Zb - Zb.dot(n) * n
    a = a / np.linalg.norm(a)
    bb = np.cross(n, a)
    return a, bb, n


def rotor_C(rt):
    a, bb, n = rotor_frame(rt['n'])
    sg = 1.0 if rt['s'] > 0 else -1.0
    return np.column_stack([a, sg * bb, n])


def common_period(rotors):
    lcm_b, gcd_a = 1, 0
    for rt in rotors:
        fr = rt['s']
        lcm_b = lcm_b * fr.denominator // math.gcd(lcm_b, fr.denominator)
        gcd_a = math.gcd(gcd_a, abs(fr.numerator))
    return 2 * np.pi * lcm_b / gcd_a, Fraction(2 * lcm_b, gcd_a)


NH = 4   # harmonics fitted (true degree is 2)


class System:
    """Global M(psi), C(psi), K(psi), f(psi) of one case, from per-rotor Fourier coefficients."""

    def __init__(self, bf, case, body=None):
        self.case = case
        self.body = case['body'] if body is None else body
        self.sup = [d for d in BODY_DOFS if d in self.body]
        self.rotors = case['rotors']
        self.nblade = sum(rt['Q'] for rt in self.rotors)
        self.n = 2 * self.nblade + len(self.sup)
        self.Tc, self.Tc_over_pi = common_period(self.rotors)
        self.fit_resid = 0.0
        self.high_harm = 0.0
        self.blade_list = []   # (sigma, phase, kappa-scaled coeff dict, local idx, global idx, spring/damper)
        loc = np.array([0, 1] + [LOCAL_BODY[d] for d in self.sup])
        gi = 0
        for rt in self.rotors:
            sg = float(abs(rt['s']))
            C = rotor_C(rt)
            ev, rho, kap = rt['e'], rt['rho'], rt['kappa']
            # Fourier coefficients in the own azimuth
            npt = 4 * NH + 4
            th_ = 2 * np.pi * np.arange(npt) / npt
            A, G, K, f = bf.eval(th_, sg, ev, rho, C, rt['p'])
            coef = {}
            for nm, Mv in (('A', A), ('G', G), ('K', K), ('f', f)):
                Mv = kap * Mv
                c0 = Mv.mean(axis=0)
                cs = [(2 * np.tensordot(np.cos(k * th_), Mv, 1) / npt,
                       2 * np.tensordot(np.sin(k * th_), Mv, 1) / npt) for k in range(1, NH + 1)]
                for k in (3, 4):
                    self.high_harm = max(self.high_harm, np.abs(cs[k - 1][0]).max(), np.abs(cs[k - 1][1]).max())
                coef[nm] = (c0, cs[:2])
            # verify the Fourier representation at random azimuths
            tr = np.random.default_rng(1).uniform(0, 2 * np.pi, 7)
            Ar, Gr, Kr, fr_ = bf.eval(tr, sg, ev, rho, C, rt['p'])
            for nm, Mv in (('A', Ar), ('G', Gr), ('K', Kr), ('f', fr_)):
                self.fit_resid = max(self.fit_resid, np.abs(kap * Mv - self._fourier(coef[nm], tr)).max())
            # harmonics 0..2 restricted to the present local dofs, stacked for the assembly
            jx = np.ix_(loc, loc)

            def restrict(cf, mat=True):
                c0, cs = cf
                lst = [c0] + [m for pair in cs for m in pair]
                return np.array([m[jx] if mat else m[loc] for m in lst])
            stack = np.stack([restrict(coef[nm]) for nm in ('A', 'G', 'K')], axis=1)   # (5, 3, k, k)
            fstack = restrict(coef['f'], mat=False)                                      # (5, k)
            Ib = kap * rho**2 * (1 - ev)**2 / 3
            epsr = 1.5 * ev / (1 - ev)
            kb = rt['P']**2 - 1 - epsr
            kz = rt['W']**2 - epsr
            spring = (Ib * sg**2 * kb, Ib * sg**2 * kz, Ib * sg * rt['etab'], Ib * sg * rt['etaz'])
            for q in range(rt['Q']):
                glob = np.array([gi, gi + 1] + list(range(2 * self.nblade, self.n)))
                self.blade_list.append(dict(sig=sg, phase=2 * np.pi * q / rt['Q'], coef=coef,
                                            loc=loc, glob=glob, spring=spring, bi=gi,
                                            stack=stack, fstack=fstack))
                gi += 2
        # constant part: support + root springs/dampers
        n = self.n
        self.M0 = np.zeros((n, n)); self.C0 = np.zeros((n, n)); self.K0 = np.zeros((n, n))
        for bl in self.blade_list:
            i = bl['bi']
            kb, kz, cb, cz = bl['spring']
            self.K0[i, i] += kb; self.K0[i + 1, i + 1] += kz
            self.C0[i, i] += cb; self.C0[i + 1, i + 1] += cz
        for k, d in enumerate(self.sup):
            mass, om, zt = self.body[d]
            i = 2 * self.nblade + k
            self.M0[i, i] += mass
            self.K0[i, i] += mass * om**2
            self.C0[i, i] += 2 * zt * om * mass

    @staticmethod
    def _fourier(cf, thv):
        c0, cs = cf
        out = np.broadcast_to(c0, (len(thv),) + c0.shape).copy()
        for k, (ck, sk) in enumerate(cs, start=1):
            out += np.multiply.outer(np.cos(k * thv), ck) + np.multiply.outer(np.sin(k * thv), sk)
        return out

    def assemble(self, psiv):
        psiv = np.atleast_1d(np.asarray(psiv, float))
        npt = len(psiv)
        n = self.n
        M = np.broadcast_to(self.M0, (npt, n, n)).copy()
        C = np.broadcast_to(self.C0, (npt, n, n)).copy()
        K = np.broadcast_to(self.K0, (npt, n, n)).copy()
        F = np.zeros((npt, n))
        ar = np.arange(npt)[:, None, None]
        for bl in self.blade_list:
            thv = bl['sig'] * psiv + bl['phase']
            basis = np.stack([np.ones_like(thv), np.cos(thv), np.sin(thv), np.cos(2 * thv), np.sin(2 * thv)], axis=1)
            mats = np.tensordot(basis, bl['stack'], 1)          # (npt, 3, k, k): A, G, K restricted
            fv = basis @ bl['fstack']                            # (npt, k)
            gl = bl['glob']
            ix = (ar, gl[None, :, None], gl[None, None, :])
            M[ix] += mats[:, 0]
            C[ix] += mats[:, 1]
            K[ix] += mats[:, 2]
            F[:, gl] += fv
        return M, C, K, F

    def state_matrix(self, psiv):
        M, C, K, _ = self.assemble(psiv)
        n = self.n
        Minv = np.linalg.inv(M)
        S = np.zeros((M.shape[0], 2 * n, 2 * n))
        S[:, :n, n:] = np.eye(n)
        S[:, n:, :n] = -Minv @ K
        S[:, n:, n:] = -Minv @ C
        return S


# =====================================================================================
# 3. Monodromy
# =====================================================================================
def tree_product(steps):
    """steps[k] is the k-th step matrix; returns steps[-1] @ ... @ steps[0]."""
    while len(steps) > 1:
        if len(steps) % 2:
            last = steps[-1:]
            steps = steps[:-1]
        else:
            last = None
        steps = steps[1::2] @ steps[0::2]
        if last is not None:
            steps = np.concatenate([steps, last])
    return steps[0]


def monodromy_rk4(sysm, N, chunk=2000):
    h = sysm.Tc / N
    m = 2 * sysm.n
    I = np.eye(m)
    Phi = np.eye(m)
    trace_int = 0.0
    for k0 in range(0, N, chunk):
        k1 = min(N, k0 + chunk)
        ks = np.arange(k0, k1)
        nodes = np.empty(2 * len(ks) + 1)
        nodes[0::2] = np.append(ks, k1) * h
        nodes[1::2] = (ks + 0.5) * h
        S = sysm.state_matrix(nodes)
        S0, Sm, S1 = S[0:-1:2], S[1::2], S[2::2]
        K1 = S0
        K2 = Sm @ (I + 0.5 * h * K1)
        K3 = Sm @ (I + 0.5 * h * K2)
        K4 = S1 @ (I + h * K3)
        steps = I + h / 6 * (K1 + 2 * K2 + 2 * K3 + K4)
        Phi = tree_product(steps) @ Phi
        tr = np.trace(S, axis1=1, axis2=2)
        trace_int += h / 6 * (tr[0:-1:2] + 4 * tr[1::2] + tr[2::2]).sum()   # Simpson
    return Phi, trace_int


def monodromy_dop853(sysm, rtol=1e-13, atol=1e-15):
    m = 2 * sysm.n

    def rhs(t, yv):
        S = sysm.state_matrix(np.array([t]))[0]
        return (S @ yv.reshape(m, m)).ravel()
    sol = solve_ivp(rhs, (0, sysm.Tc), np.eye(m).ravel(), method='DOP853', rtol=rtol, atol=atol)
    return sol.y[:, -1].reshape(m, m), sol.nfev


def match_err(la, lb):
    la = np.asarray(la); lb = np.asarray(lb)
    D = np.abs(la[:, None] - lb[None, :])
    r, c = linear_sum_assignment(D)
    return D[r, c].max()


def sort_re_im(lam):
    # (real, imag); the real part rounded to 10 digits so that numerically repeated
    # multipliers (decoupled identical modes) are listed together, conjugates in order
    return sorted(lam, key=lambda v: (round(v.real, 10), v.imag))


def isolated_multipliers(case):
    Tc, _ = common_period(case['rotors'])
    out = []
    for rt in case['rotors']:
        sg = float(abs(rt['s']))
        for q in range(rt['Q']):
            for eta, fr in ((rt['etab'], rt['P']), (rt['etaz'], rt['W'])):
                for lam in np.roots([1.0, eta, fr**2]):
                    out.append(np.exp(sg * lam * Tc))
    return np.array(out)


def floquet(sysm, tol, N0, Nmax=2**19):
    """RK4 with N and 2N steps; N doubled until ||Phi_N - Phi_2N||_max / ||Phi_2N||_max < tol
    (or until the difference stops shrinking: round-off floor)."""
    N = N0
    t0 = time.time()
    Phi_a, _ = monodromy_rk4(sysm, N)
    dprev = np.inf
    while True:
        Phi_b, trint = monodromy_rk4(sysm, 2 * N)
        d = np.abs(Phi_a - Phi_b).max() / np.abs(Phi_b).max()
        if d < tol or 2 * N >= Nmax or d > dprev / 4:
            break
        N *= 2
        Phi_a = Phi_b
        dprev = d
    return dict(N=N, Phi_N=Phi_a, Phi=Phi_b, dPhi=d, trint=trint, t=time.time() - t0)


def fmt(v):
    return f"({v.real:.12g}, {v.imag:.12g}),"


def run_case(bf, case, tol, out):
    sysm = System(bf, case)
    pr = lambda *a: print(*a, file=out, flush=True)
    pr('=' * 96)
    pr(f"CASE {case['name']}")
    for r, rt in enumerate(case['rotors'], 1):
        C = rotor_C(rt)
        pr(f"  rotor {r}: Q={rt['Q']}, s={rt['s']}, p={tuple(float(v) for v in rt['p'])}, n={tuple(float(v) for v in rt['n'])}, "
           f"rho={rt['rho']}, kappa={rt['kappa']}, blades {rt['blades']} "
           f"(e={rt['e']}, P={rt['P']}, W={rt['W']}, eta_b={rt['etab']}, eta_z={rt['etaz']})")
        pr(f"           C = [a, sgn(s) b, n] = {np.array2string(C, precision=6, suppress_small=True).replace(chr(10), '')},"
           f" det = {np.linalg.det(C):+.0f}")
    pr("  body: " + ", ".join(f"{d} = (M/I {v[0]}, w {v[1]}, zeta {v[2]})" for d, v in sysm.body.items()))
    pr(f"  common period T_c = {sysm.Tc_over_pi} pi;  dof = {sysm.n}, state dimension = {2 * sysm.n}")
    pr(f"  Fourier representation of the blade coefficients: max residual at random azimuths = {sysm.fit_resid:.2e},"
       f" max harmonic 3/4 coefficient = {sysm.high_harm:.2e}")
    psc = np.linspace(0, sysm.Tc, 37)
    _, _, _, F = sysm.assemble(psc)
    pr(f"  equilibrium: max |generalized force at the zero state| over psi = {np.abs(F).max():.2e}")
    # sweep start N: about 3000 steps per revolution of the fastest rotor
    smax = max(float(abs(rt['s'])) for rt in case['rotors'])
    N0 = int(np.ceil(3000 * smax * sysm.Tc / (2 * np.pi) / 1000) * 1000)
    res = floquet(sysm, tol, N0)
    Phi = res['Phi']
    lam = np.linalg.eigvals(Phi)
    lamN = np.linalg.eigvals(res['Phi_N'])
    t1 = time.time()
    Phid, nfev = monodromy_dop853(sysm)
    lamd = np.linalg.eigvals(Phid)
    tdop = time.time() - t1
    pr(f"  RK4: N = {res['N']} and 2N = {2 * res['N']} steps over T_c ({res['t']:.1f} s):"
       f" ||Phi_N - Phi_2N||_max/||Phi||_max = {res['dPhi']:.2e}, max multiplier diff = {match_err(lam, lamN):.2e}")
    pr(f"  DOP853 (rtol 1e-13, atol 1e-15, {nfev} rhs evaluations, {tdop:.1f} s): ||Phi_RK4(2N) - Phi_DOP853||_max = "
       f"{np.abs(Phi - Phid).max():.2e}, max multiplier diff = {match_err(lam, lamd):.2e}")
    pr(f"  Liouville: det Phi = {np.linalg.det(Phi):.12g}, exp(int_0^Tc tr S) = {np.exp(res['trint']):.12g}")
    pr(f"  spectral radius = {max(abs(lam)):.12g}")
    pr(f"  Floquet multipliers over T_c, sorted by (real, imag), count = {len(lam)}:")
    for v in sort_re_im(lam):
        pr("    " + fmt(v))
    # isolated-rotor sanity check
    sys0 = System(bf, case, body={})
    r0 = floquet(sys0, tol, N0)
    lam0 = np.linalg.eigvals(r0['Phi'])
    iso = isolated_multipliers(case)
    pr(f"  sanity: body dofs removed ({len(lam0)} multipliers, RK4 N = {2 * r0['N']}) vs union of fixed-hub blade values:"
       f" max |difference| = {match_err(lam0, iso):.2e}")
    return lam, sysm


def body_reference_check(bf, tol, out):
    """Optional (--body-reference): one rotor at p = (0, 0, h), n = +z, s = +1 reproduces the
    earlier single-rotor reference body_reference.py (same directory), its cases B and C."""
    import os
    sys.dont_write_bytecode = True      # leave no __pycache__ next to the references
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import body_reference as BR
    model = BR.Model(BR.blade_linear_eom('xy'))
    for cb in (BR.caseB, BR.caseC):
        rt = dict(Q=cb['Q'], s=Fraction(1), p=np.array([0, 0, cb['h']]), n=np.array([0, 0, 1.0]), rho=1.0,
                  kappa=1.0, e=cb['e'], P=cb['Pb'], W=cb['nz'], etab=cb['etab'], etaz=cb['etaz'][0], blades='-')
        sysm = System(bf, dict(name=cb['name'], rotors=[rt], body=cb['support']))
        r = floquet(sysm, tol, 10000)
        Phi_br, _ = BR.monodromy_rk4(model, cb, 2 * r['N'])
        d = match_err(np.linalg.eigvals(r['Phi']), np.linalg.eigvals(Phi_br))
        print(f"check vs body_reference.py case {cb['name']}: max multiplier difference = {d:.2e}", file=out)


def main():
    args = [a for a in sys.argv[1:] if not a.startswith('--')]
    tol = float(args[0]) if args else 1e-11
    out = sys.stdout
    t0 = time.time()
    print(__doc__.strip().split('\n')[0], file=out)
    print(f"sympy derivation of the generic blade (R_B = R_x(phi) R_y(theta)) ...", file=out, flush=True)
    bf = BladeFuns()
    print(f"  done in {time.time() - t0:.1f} s; RK4 tolerance on ||Phi_N - Phi_2N||_max/||Phi||_max: {tol:g}", file=out)
    cases = make_cases()
    results = {}
    for case in cases:
        lam, _ = run_case(bf, case, tol, out)
        results[case['name']] = lam
    # extra check: the tail rotor of main_tail_xy described with n -> -n, s -> -s is the same
    # physical rotor (only the sign of its flap coordinate changes)
    c3 = [c for c in cases if c['name'] == 'main_tail_xy'][0]
    alt = dict(c3, name='main_tail_xy (tail as n=(0,-1,0), s=-9/2)',
               rotors=[c3['rotors'][0], rotor(2, Fraction(-9, 2), (1.2, 0, 0.1), (0, -1, 0), 0.2, 0.05, 'C')])
    sa = System(bf, alt)
    ra = floquet(sa, tol, 27000)
    la = np.linalg.eigvals(ra['Phi'])
    print('=' * 96, file=out)
    print(f"check: main_tail_xy with its tail described as n=(0,-1,0), s=-9/2 (same physical rotor):"
          f" max multiplier difference to main_tail_xy = {match_err(la, results['main_tail_xy']):.2e}", file=out)
    if '--body-reference' in sys.argv:
        body_reference_check(bf, tol, out)
    print(f"\nTotal run time {time.time() - t0:.1f} s", file=out)


if __name__ == '__main__':
    main()
