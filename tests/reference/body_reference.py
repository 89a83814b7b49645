#!/usr/bin/env python3
"""
Independent reference computation: linearized Lagrangian equations of motion of a
Q-bladed articulated rotor (rigid blades, flap + lag hinges at offset e) on a rigid
support that can translate (x, y) and rotate (roll phi about X, pitch theta about Y,
around a pivot h below the hub), and their Floquet multipliers over one revolution.

Nondimensional: lengths / R, time psi = Omega t, ' = d/dpsi, masses / m_b.

Method
  * exact kinematics of a blade element, exact kinetic energy integrated over the span
    (the element position is linear in rho, so the span integral is closed-form);
  * second-order Taylor expansion of T about the zero state with sympy
    (gradient + Hessian w.r.t. the 12 per-blade variables q, q');
  * Lagrange's equations with Rayleigh dissipation applied to the quadratic Lagrangian;
  * monodromy matrix by classical RK4 (N and 2N steps, plus scipy DOP853 cross-check).

Run:  /tmp/refenv/bin/python body_reference.py      (needs numpy, scipy, sympy)
"""
import sys
import time
import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

np.set_printoptions(linewidth=160)

# ----------------------------------------------------------------------------------
# 1. Symbolic per-blade kinetic energy and its quadratic expansion
# ----------------------------------------------------------------------------------
# local per-blade variable order: beta, zeta, x, y, phi, theta
b, z, X, Y, ph, th = sp.symbols('beta zeta x y phi theta', real=True)
bd, zd, Xd, Yd, phd, thd = sp.symbols('betad zetad xd yd phid thetad', real=True)
psq, e, h = sp.symbols('psi_q e h', real=True)
qs = [b, z, X, Y, ph, th]
qds = [bd, zd, Xd, Yd, phd, thd]
NL = 6


def Rx(a):
    return sp.Matrix([[1, 0, 0], [0, sp.cos(a), -sp.sin(a)], [0, sp.sin(a), sp.cos(a)]])


def Ry(a):
    return sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])


def Rz(a):
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


def blade_quadratic(order='xy'):
    """Return (T0, g, H) of the blade kinetic energy expanded about zero in w=(q, q')."""
    RB = Rx(ph) * Ry(th) if order == 'xy' else Ry(th) * Rx(ph)
    # rotating-frame unit vector along the deflected blade (r_rot = (e,0,0) + rho*u)
    u = sp.Matrix([sp.cos(b) * sp.cos(z), -sp.cos(b) * sp.sin(z), sp.sin(b)])
    P0 = sp.Matrix([X, Y, 0]) + RB * (sp.Matrix([0, 0, h]) + Rz(psq) * sp.Matrix([e, 0, 0]))  # hinge
    P1 = RB * Rz(psq) * u                                                                      # dP/drho

    def ddpsi(vec):  # total derivative along motion, psi_q' = 1
        out = vec.diff(psq)
        for qi, qdi in zip(qs, qds):
            out += vec.diff(qi) * qdi
        return out

    V0 = ddpsi(P0)
    V1 = ddpsi(P1)
    Lb = 1 - e
    # T = 1/2 * int_0^Lb |V0 + rho V1|^2 drho / Lb    (blade mass = 1)
    T = sp.Rational(1, 2) * (V0.dot(V0) + Lb * V0.dot(V1) + Lb**2 / 3 * V1.dot(V1))
    w = qs + qds
    zero = {v: 0 for v in w}
    T0 = sp.simplify(T.subs(zero))
    g = [sp.simplify(T.diff(wi).subs(zero)) for wi in w]
    H = sp.zeros(12, 12)
    for i in range(12):
        dTi = T.diff(w[i])
        for j in range(i, 12):
            Hij = sp.simplify(sp.expand_trig(dTi.diff(w[j]).subs(zero)))
            H[i, j] = Hij
            H[j, i] = Hij
    return T0, g, H


def blade_linear_eom(order='xy'):
    """Per-blade contribution to  A q'' + G q' + K q + f = 0  (blade inertia only)."""
    T0, g, H = blade_quadratic(order)
    A = H[6:, 6:]            # d2T/dqd dqd
    B = H[6:, :6]            # d2T/dqd dq   (T2 contains qd^T B q)
    Hqq = H[:6, :6]
    gd = sp.Matrix(g[6:])
    gq = sp.Matrix(g[:6])
    # d/dpsi(dL/dqd) - dL/dq = A q'' + (A' + B - B^T) q' + (B' - Hqq) q + (gd' - gq)
    G = (A.diff(psq) + B - B.T).applyfunc(sp.simplify)
    K = (B.diff(psq) - Hqq).applyfunc(sp.simplify)
    f = (gd.diff(psq) - gq).applyfunc(sp.simplify)
    return T0, A, G, K, f


def make_vec_fun(Msym):
    """Lambdify a symbolic matrix to a vectorized function of (psi_q array, e, h)."""
    flat = list(Msym)
    fun = sp.lambdify((psq, e, h), flat, 'numpy')
    shape = Msym.shape

    def F(psi_arr, ev, hv):
        vals = fun(psi_arr, ev, hv)
        out = np.empty((len(psi_arr),) + shape)
        for k, v in enumerate(vals):
            out[:, k // shape[1], k % shape[1]] = np.broadcast_to(np.asarray(v, float), psi_arr.shape)
        return out
    return F


# ----------------------------------------------------------------------------------
# 2. Assembly of the global periodic system
# ----------------------------------------------------------------------------------
class Model:
    def __init__(self, eom):
        T0, A, G, K, f = eom
        self.sym = dict(T0=T0, A=A, G=G, K=K, f=f)
        self.fA = make_vec_fun(A)
        self.fG = make_vec_fun(G)
        self.fK = make_vec_fun(K)
        self.ff = make_vec_fun(f)

    def assemble(self, p, psi):
        """Global M, C, K (and constant term) at the array of azimuths psi.
        Global order: beta_1..beta_Q, zeta_1..zeta_Q, [x, y], [phi, theta]."""
        Q, ev, hv = p['Q'], p['e'], p['h']
        sup = [s for s in ('x', 'y', 'phi', 'theta') if s in p['support']]
        nb = 2 * Q
        n = nb + len(sup)
        npsi = len(psi)
        M = np.zeros((npsi, n, n)); C = np.zeros_like(M); K = np.zeros_like(M); F = np.zeros((npsi, n, 1))
        supidx_local = {'x': 2, 'y': 3, 'phi': 4, 'theta': 5}
        Ib = (1 - ev)**2 / 3
        eps = 1.5 * ev / (1 - ev)
        kb = p['Pb']**2 - 1 - eps
        kz = p['nz']**2 - eps
        for q in range(Q):
            psiq = psi + 2 * np.pi * q / Q
            # map local -> global (dropping absent support dofs)
            loc = [0, 1] + [supidx_local[s] for s in sup]
            glo = [q, Q + q] + list(range(nb, n))
            li = np.array(loc); gi = np.array(glo)
            Ab = self.fA(psiq, ev, hv); Gb = self.fG(psiq, ev, hv)
            Kb = self.fK(psiq, ev, hv); fb = self.ff(psiq, ev, hv)
            M[:, gi[:, None], gi[None, :]] += Ab[:, li[:, None], li[None, :]]
            C[:, gi[:, None], gi[None, :]] += Gb[:, li[:, None], li[None, :]]
            K[:, gi[:, None], gi[None, :]] += Kb[:, li[:, None], li[None, :]]
            F[:, gi, :] += fb[:, li, :]
            # hinge springs / dampers
            K[:, q, q] += Ib * kb
            K[:, Q + q, Q + q] += Ib * kz
            C[:, q, q] += Ib * p['etab']
            C[:, Q + q, Q + q] += Ib * p['etaz'][q]
        for k, s in enumerate(sup):
            mass, om, zt = p['support'][s]
            i = nb + k
            M[:, i, i] += mass
            K[:, i, i] += mass * om**2
            C[:, i, i] += 2 * zt * om * mass
        return M, C, K, F


def first_order(M, C, K):
    n = M.shape[-1]
    Minv = np.linalg.inv(M)
    S = np.zeros(M.shape[:-2] + (2 * n, 2 * n))
    S[..., :n, n:] = np.eye(n)
    S[..., n:, :n] = -Minv @ K
    S[..., n:, n:] = -Minv @ C
    return S


def monodromy_rk4(model, p, N):
    psi = np.linspace(0.0, 2 * np.pi, 2 * N + 1)   # nodes at multiples of h/2
    M, C, K, _ = model.assemble(p, psi)
    S = first_order(M, C, K)
    hstep = 2 * np.pi / N
    Phi = np.eye(S.shape[-1])
    for k in range(N):
        S0, Sm, S1 = S[2 * k], S[2 * k + 1], S[2 * k + 2]
        k1 = S0 @ Phi
        k2 = Sm @ (Phi + 0.5 * hstep * k1)
        k3 = Sm @ (Phi + 0.5 * hstep * k2)
        k4 = S1 @ (Phi + hstep * k3)
        Phi = Phi + hstep / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return Phi, S


def monodromy_dop853(model, p):
    n2 = None

    def rhs(t, yv):
        M, C, K, _ = model.assemble(p, np.array([t]))
        S = first_order(M, C, K)[0]
        nn = S.shape[0]
        return (S @ yv.reshape(nn, nn)).ravel()
    M, C, K, _ = model.assemble(p, np.array([0.0]))
    nn = 2 * M.shape[-1]
    sol = solve_ivp(rhs, (0, 2 * np.pi), np.eye(nn).ravel(), method='DOP853', rtol=1e-13, atol=1e-14)
    return sol.y[:, -1].reshape(nn, nn)


def sort_eigs(lam):
    return sorted(lam, key=lambda v: (round(abs(v), 11), np.angle(v)))


def fmt(c):
    return f"{c.real:+.12g} {c.imag:+.12g}j   |z| = {abs(c):.12g}   arg = {np.angle(c):+.12g}"


# ----------------------------------------------------------------------------------
# 3. Multiblade (Coleman) transformation for isotropic cases -> constant system check
# ----------------------------------------------------------------------------------
def multiblade_constant_system(model, p, psis):
    """Transform blade dofs to multiblade coordinates; returns constant matrices
    (evaluated at several psi) for isotropic support and Q >= 3."""
    Q = p['Q']
    n = 2 * Q + len(p['support'])

    def Tmat(ps):
        T = np.eye(n); Td = np.zeros((n, n)); Tdd = np.zeros((n, n))
        for blk in (0, Q):                       # flap block, lag block
            for q in range(Q):
                a = ps + 2 * np.pi * q / Q
                row = blk + q
                cols = [1.0]; d1 = [0.0]; d2 = [0.0]
                for m in range(1, (Q - 1) // 2 + 1):
                    cols += [np.cos(m * a), np.sin(m * a)]
                    d1 += [-m * np.sin(m * a), m * np.cos(m * a)]
                    d2 += [-m * m * np.cos(m * a), -m * m * np.sin(m * a)]
                if Q % 2 == 0:
                    cols += [(-1.0)**q]; d1 += [0.0]; d2 += [0.0]
                T[row, blk:blk + Q] = cols; Td[row, blk:blk + Q] = d1; Tdd[row, blk:blk + Q] = d2
        return T, Td, Tdd
    out = []
    M, C, K, _ = model.assemble(p, np.array(psis))
    for i, ps in enumerate(psis):
        T, Td, Tdd = Tmat(ps)
        Ti = np.linalg.inv(T)
        Mt = Ti @ M[i] @ T
        Ct = Ti @ (2 * M[i] @ Td + C[i] @ T)
        Kt = Ti @ (M[i] @ Tdd + C[i] @ Td + K[i] @ T)
        out.append((Mt, Ct, Kt))
    return out


# ----------------------------------------------------------------------------------
# 4. Cases
# ----------------------------------------------------------------------------------
caseA = dict(name='A', Q=3, e=0.05, Pb=1.1, nz=0.3, etab=0.0, etaz=[0.0] * 3, h=0.3,
             support={'x': (85., 0.6, 0.0), 'y': (85., 0.6, 0.0),
                      'phi': (200., 0.4, 0.0), 'theta': (200., 0.4, 0.0)})
caseB = dict(name='B', Q=4, e=0.05, Pb=1.05, nz=0.3, etab=0.02, etaz=[0.05] * 4, h=0.25,
             support={'x': (60., 0.55, 0.02), 'y': (35., 0.7, 0.03),
                      'phi': (150., 0.45, 0.02), 'theta': (400., 0.35, 0.01)})
caseC = dict(name='C', Q=2, e=0.04, Pb=1.08, nz=0.35, etab=0.0, etaz=[0.03] * 2, h=0.2,
             support={'phi': (120., 0.5, 0.01), 'theta': (300., 0.3, 0.02)})
caseD = dict(caseB, name='D', etaz=[0.0, 0.05, 0.05, 0.05])
caseA_xy = dict(caseA, name='A-xy (case A without roll/pitch)', support={'x': (85., 0.6, 0.0), 'y': (85., 0.6, 0.0)})
caseColeman = dict(name='Coleman check (Q=4, x-y only)', Q=4, e=0.05, Pb=1.1, nz=0.3, etab=0.0, etaz=[0.0] * 4,
                   h=0.3, support={'x': (85., 0.6, 0.0), 'y': (85., 0.6, 0.0)})


def print_params(p):
    print(f"  Q = {p['Q']}, e = {p['e']}, P_beta = {p['Pb']}, nu_zeta = {p['nz']}, "
          f"eta_beta = {p['etab']}, eta_zeta(per blade) = {p['etaz']}, h = {p['h']}")
    for s, (m, om, zt) in p['support'].items():
        lab = 'mu' if s in ('x', 'y') else 'I'
        print(f"  {s:5s}: {lab} = {m}, omega = {om}, zeta = {zt}")
    absent = [s for s in ('x', 'y', 'phi', 'theta') if s not in p['support']]
    if absent:
        print(f"  (degrees of freedom omitted: {', '.join(absent)})")


def run_case(model, p, N=20000, extra=None):
    print('=' * 100)
    print(f"CASE {p['name']}")
    print_params(p)
    t0 = time.time()
    Phi1, _ = monodromy_rk4(model, p, N)
    Phi2, S2 = monodromy_rk4(model, p, 2 * N)
    lam1 = np.linalg.eigvals(Phi1)
    lam2 = np.linalg.eigvals(Phi2)
    Phid = monodromy_dop853(model, p)
    lamd = np.linalg.eigvals(Phid)
    # match eigenvalues between runs
    def match_err(la, lb):
        return max(min(abs(a - bb) for bb in lb) for a in la)
    lam = sort_eigs(lam2)
    n2 = Phi2.shape[0]
    print(f"  state dimension = {n2}; RK4 steps N = {N} and {2*N}; ({time.time()-t0:.1f} s)")
    print(f"  ||Phi(N) - Phi(2N)||_max = {np.abs(Phi1 - Phi2).max():.3e},  "
          f"max eig diff RK4(N) vs RK4(2N) = {match_err(lam2, lam1):.3e},  "
          f"RK4(2N) vs DOP853(rtol 1e-13) = {match_err(lam2, lamd):.3e}")
    # Liouville: det Phi = exp(int tr S)
    trS = np.trace(S2, axis1=1, axis2=2)
    hh = 2 * np.pi / (len(trS) - 1)
    integ = hh / 3 * (trS[0] + trS[-1] + 4 * trS[1:-1:2].sum() + 2 * trS[2:-1:2].sum())
    print(f"  Liouville check: det(Phi) = {np.linalg.det(Phi2):.12g},  exp(int tr A dpsi) = {np.exp(integ):.12g}")
    print("  Floquet multipliers (sorted by modulus, then argument):")
    for i, v in enumerate(lam):
        lg = np.log(v) / (2 * np.pi)
        print(f"   {i+1:2d}: {fmt(v)}    ln(z)/2pi = {lg.real:+.10f} {lg.imag:+.10f}j")
    mx = max(abs(v) for v in lam)
    print(f"  largest modulus = {mx:.12g}   (growth rate ln|z|/2pi = {np.log(mx)/(2*np.pi):.10f} per rad)")
    if extra:
        extra(lam, Phi2)
    return lam


def reciprocal_check(lam, Phi):
    errs = [min(abs(zz * w - 1) for w in lam) for zz in lam]
    print(f"  reciprocal-pair check (undamped): max_z min_z' |z*z' - 1| = {max(errs):.3e};  "
          f"|det Phi - 1| = {abs(np.linalg.det(Phi) - 1):.3e}")


def constant_coeff_check(model, p, lam):
    psis = [0.0, 0.37, 1.234, 2.9, 4.4]
    mats = multiblade_constant_system(model, p, psis)
    var = max(max(np.abs(m[k] - mats[0][k]).max() for k in range(3)) for m in mats)
    Mt, Ct, Kt = mats[0]
    n = Mt.shape[0]
    Ssys = first_order(Mt, Ct, Kt)
    s = np.linalg.eigvals(Ssys)
    print(f"  multiblade transform: max variation of transformed M,C,K over psi = {var:.3e} (constant-coefficient)")
    mult = np.exp(2 * np.pi * s)
    err = max(min(abs(a - bb) for bb in lam) for a in mult)
    print(f"  max |exp(2 pi s) - Floquet multiplier| = {err:.3e}")
    print("  fixed-frame eigenvalues s of the constant multiblade system with Re s > 1e-9:")
    for v in sorted(s, key=lambda c: (-c.real, c.imag)):
        if v.real > 1e-9:
            print(f"     s = {v.real:+.10f} {v.imag:+.10f}j   -> |exp(2 pi s)| = {np.exp(2*np.pi*v.real):.10f}")
    return s


def main():
    t0 = time.time()
    print("Deriving per-blade kinetic energy expansion with sympy (R_B = Rx(phi) Ry(theta)) ...")
    eom = blade_linear_eom('xy')
    model = Model(eom)
    print(f"  done in {time.time()-t0:.1f} s")
    T0, A, G, K, f = eom
    names = ['beta', 'zeta', 'x', 'y', 'phi', 'theta']
    print("\nPer-blade contributions (blade inertia only), local order (beta, zeta, x, y, phi, theta),")
    print("psi_q = blade azimuth; equation i:  sum_j A_ij q_j'' + G_ij q_j' + K_ij q_j + f_i = 0")
    print(f"T0 (zero state) = {sp.simplify(T0)}")
    for nm, Msym in (('A (mass)', A), ('G (gyroscopic/Coriolis, = A\' + B - B^T)', G), ('K (blade-inertia stiffness, = B\' - H_qq)', K)):
        print(f"\n{nm}:")
        for i in range(6):
            for j in range(6):
                if Msym[i, j] != 0:
                    print(f"  [{names[i]},{names[j]}] = {sp.factor(sp.simplify(Msym[i, j]))}")
    print("\nconstant (zero-state) generalized force f per blade:")
    for i in range(6):
        print(f"  f[{names[i]}] = {sp.simplify(f[i])}")

    # ---- equilibrium check: sum of f over blades must vanish identically ----
    print("\nEquilibrium check (zero state, zero velocity):")
    psi = sp.symbols('psi', real=True)
    for Q in (2, 3, 4):
        tot = [sp.simplify(sp.expand_trig(sum(f[i].subs(psq, psi + 2 * sp.pi * qq / Q) for qq in range(Q))))
               for i in range(6)]
        print(f"  Q = {Q}: sum_q f = {tot}")
    # ---- isolated-blade check ----
    ev = 0.05; Ib = (1 - ev)**2 / 3; eps = 1.5 * ev / (1 - ev)
    Ab = model.fA(np.array([0.3]), ev, 0.3)[0]; Kb = model.fK(np.array([0.3]), ev, 0.3)[0]
    Pb, nz = 1.1, 0.3
    print("\nIsolated blade (support locked), e = 0.05:")
    print(f"  A_bb = {Ab[0,0]:.15g} (I_b = {Ib:.15g}),  A_zz = {Ab[1,1]:.15g}")
    print(f"  flap freq^2 = (K_bb + I_b k_beta)/A_bb = {(Kb[0,0] + Ib*(Pb**2-1-eps))/Ab[0,0]:.15g}  (P_beta^2 = {Pb**2})")
    print(f"  lag  freq^2 = (K_zz + I_b k_zeta)/A_zz = {(Kb[1,1] + Ib*(nz**2-eps))/Ab[1,1]:.15g}  (nu_zeta^2 = {nz**2})")

    # ---- ordering-independence check of the linearization ----
    print("\nRotation-order check: re-derive with R_B = Ry(theta) Rx(phi) and compare linear EOM")
    eom2 = blade_linear_eom('yx')
    model2 = Model(eom2)
    pt = np.linspace(0, 2 * np.pi, 7)
    d = 0.0
    for fa, fb in ((model.fA, model2.fA), (model.fG, model2.fG), (model.fK, model2.fK), (model.ff, model2.ff)):
        d = max(d, np.abs(fa(pt, 0.05, 0.3) - fb(pt, 0.05, 0.3)).max())
    print(f"  max |difference| of A, G, K, f between the two orders = {d:.3e}")
    print(f"  sympy difference G: {sp.simplify(eom[2] - eom2[2]) == sp.zeros(6, 6)},"
          f"  K: {sp.simplify(eom[3] - eom2[3]) == sp.zeros(6, 6)}")

    # ---- Floquet analysis ----
    N = int(sys.argv[1]) if len(sys.argv) > 1 else 20000
    lamA = run_case(model, caseA, N, extra=reciprocal_check)
    constant_coeff_check(model, caseA, lamA)
    run_case(model, caseB, N)
    run_case(model, caseC, N)
    run_case(model, caseD, N)
    print("\nSanity check (b): x-y only")
    lamAxy = run_case(model, caseA_xy, N, extra=reciprocal_check)
    constant_coeff_check(model, caseA_xy, lamAxy)
    lamCol = run_case(model, caseColeman, N, extra=reciprocal_check)
    s = constant_coeff_check(model, caseColeman, lamCol)
    ref = 0.01368683 + 0.63164522j
    best = min(s, key=lambda v: abs(v - ref))
    print(f"  reference Coleman s = {ref.real:.8f} +/- {ref.imag:.8f} i ;  closest computed s = {best.real:.10f} {best.imag:+.10f}j,"
          f"  |diff| = {abs(best-ref):.2e}")
    print(f"  expected |z| = exp(2 pi 0.01368683) = {np.exp(2*np.pi*0.01368683):.10f};  "
          f"largest Floquet modulus = {max(abs(v) for v in lamCol):.10f}")
    print(f"\nTotal run time {time.time()-t0:.1f} s")


if __name__ == '__main__':
    main()
