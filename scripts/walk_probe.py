"""Diagnostic prototype of issue 11 (not part of the package; the README's "Known limits" cites
its numbers): P1 tracks q_ref = the analytic leg IK of an upright pelvis on its nominal path
(shifted with the stance feet) and of feet targets — stance feet held where they landed, the
swing foot on its nominal path relative to the measured stance sole lifted by that sole's pad
deflection (so it aims at the ground, not at the sunk sole), a late foot descending at
``@vdesc`` m/s. Options: ``@kx=K`` a DCM feedback on the pelvis (p_d = p_0 + K (ξ − ξ_0)),
``@kfx`` / ``@kfy`` a DCM foot placement (swing target += k · (ξ − ξ_0)).

    python3 scripts/walk_probe.py OUT_DIR experiment=flat_walk controller=tracking [@kfy=1] ...

Measured (seed 0): touch-down of step 1 at −30 ms (tracking alone −46 ms with a bounce), fall
at 7.04 s (tracking alone 6.66 s)
none of the options walks.
"""
import dataclasses
import math
import sys

import numpy as np
import pinocchio as pin

from bipedrl.config import compose
from bipedrl.control.qref import pad_deflection
from bipedrl.experiment import run as R
from bipedrl.gait.ik import hip_offsets, leg_ik


class Simple:
    def __init__(self, b, opts):
        self.c = b.controller  # HybridController (P1 [+P2, P3]), built with qref off
        self.gait = b.reference.gait
        self.params = b.controller.P1.model.params
        self.m = b.controller.P1.model
        self.o = opts
        self.dt = b.cfg.dt
        self.hips = hip_offsets(self.params)
        self.ah = self.params.geometry.ankle_height
        self.reset_episode()
    def __getattr__(s, n): return getattr(s.c, n)
    def reset_episode(self):
        self.c.reset_episode()
        self.contact = np.array([True, True])
        self.cnt = np.zeros(2, int)
        self.hold = None
        self.off = np.zeros(3)
        self.prev = None
        self.dqf = np.zeros(18)
        self.lift = {}
        self.late = [None, None]
        self.desc = np.zeros(2)
        self.xi_int = np.zeros(2)
    def _swing_int(self, k, foot):
        g = self.gait
        sw = 'right' if foot == 0 else 'left'
        a = k
        while a > 0 and str(g.support[a - 1]) == sw:
            a -= 1
        b = k
        while b < len(g.t) and str(g.support[b]) == sw:
            b += 1
        return a, b
    def soles(self):
        return self.m.foot_pos - self.ah * self.m.foot_rot[:, :, 2]
    def torques(self, st, ref):
        o, g, dt = self.o, self.gait, self.dt
        k = min(int(round(st.t / dt)), len(g.t) - 1)
        self.m.update(st)
        sm = self.soles()
        fz = st.foot_normal_force()
        if self.hold is None:
            self.hold = sm.copy()
            self.sm_f = sm.copy()
        self.sm_f += (dt / self.o.get('tau_sm', 0.02)) * (sm - self.sm_f)
        # contact detection
        for i in (0, 1):
            ch = fz[i] > 50 if not self.contact[i] else fz[i] < 20
            self.cnt[i] = self.cnt[i] + 1 if ch else 0
            if self.cnt[i] >= 3:
                self.contact[i] = not self.contact[i]
                self.cnt[i] = 0
                if self.contact[i]:
                    self.hold[i] = sm[i].copy()
                    self.late[i] = None
                else:
                    self.lift[i] = sm[i] - (g.foot_pos[k, i] - g.foot_pos[k, 1-i] + self.hold[1-i])
        fp = g.foot_pos[k]
        # nominal support share
        wl = float(g.left_weight[k])
        sw_nom = str(g.support[k])
        # offset of the plan: stance feet held vs nominal, by the nominal share
        d = (self.hold - fp)  # (2,3)
        if self.contact.all():
            w = np.array([wl, 1 - wl])
        else:
            w = np.array([1.0, 0.0]) if self.contact[0] else np.array([0.0, 1.0])
        off_t = w @ d
        a = dt / o.get('tau_off', 0.05)
        self.off += a * (off_t - self.off)
        if not hasattr(self, 'd3'):
            self.d3 = self.m.model.createData()
            self.fp_e = np.zeros(2)
        pin.centerOfMass(self.m.model, self.d3, self.m.q_pin, self.m.v_pin, False)
        w_ = math.sqrt(9.81 / 1.07)
        kk = min(k, len(g.t) - 2)
        xi_m = self.d3.com[0][:2] + self.d3.vcom[0][:2] / w_
        xi_n = g.com[kk, :2] + self.off[:2] + (g.com[kk + 1, :2] - g.com[kk, :2]) / dt / w_
        self.xi_err = xi_m - xi_n
        targets = np.zeros((2, 3))
        for i in (0, 1):
            if self.contact[i]:
                targets[i] = self.hold[i]
            else:
                j = 1 - i
                rel = fp[i] - fp[j]
                dlt = float(pad_deflection(st.sole_forces[j], 1.25e5, 0.02).mean())
                p = self.sm_f[j] + rel + np.array([0, 0, dlt - self.o.get('below', 0.0)])
                # late: nominal says foot i should be down
                nominal_down = not (sw_nom == ('right' if i == 0 else 'left'))
                if nominal_down:
                    if self.late[i] is None:
                        self.late[i] = p.copy()
                        self.desc[i] = 0.0
                    self.desc[i] += o.get('vdesc', 0.1) * dt
                    p = self.late[i] - np.array([0, 0, self.desc[i]])
                kf = np.array([self.o.get('kfx', 0.0), self.o.get('kfy', 0.0)])
                # fade in over the swing, frozen in the last part
                a0, b0 = self._swing_int(k, i)
                ph = (k - a0) / max(b0 - a0, 1)
                if ph < 0.8 and not nominal_down:
                    self.fp_e = kf * self.xi_err * min(1.0, ph / 0.3)
                p = p.copy()
                p[:2] += self.fp_e
                targets[i] = p
        base = g.base_pos[k] + self.off
        K = self.o.get('kx', 0.0)
        if K > 0:
            if not hasattr(self, 'd2'):
                self.d2 = self.m.model.createData()
            pin.centerOfMass(self.m.model, self.d2, self.m.q_pin, self.m.v_pin, False)
            c, cd = self.d2.com[0][:2], self.d2.vcom[0][:2]
            w = math.sqrt(9.81 / self.o.get('zc', 1.07))
            kk = min(k, len(g.t) - 2)
            cn = g.com[kk, :2] + self.off[:2]
            cdn = (g.com[kk + 1, :2] - g.com[kk, :2]) / dt
            pn = g.zmp_model[kk] + self.off[:2]
            xi, xin = c + cd / w, cn + cdn / w
            pd_ = pn + K * (xi - xin)
            self.p_d = pd_
            if not hasattr(self, 'cc'):
                self.cc, self.ccd = c.copy(), cd.copy()
            acc = w * w * (c - pd_)
            self.ccd = self.ccd + acc * dt
            self.cc = self.cc + self.ccd * dt
            # pull the command to the nominal when in agreement (slow)
            lam = dt / self.o.get('tau_c', 1.0)
            self.cc += lam * (cn - self.cc)
            self.ccd += lam * (cdn - self.ccd)
            base = base.copy()
            base[:2] += self.cc - cn
        hips = base[None, :] + self.hips
        ankles = targets + np.array([0, 0, self.ah])
        q = g.q0[k].copy()
        try:
            q[0:6] = leg_ik(self.params, hips[0:1], ankles[0:1])[0]
            q[6:12] = leg_ik(self.params, hips[1:2], ankles[1:2])[0]
        except Exception:
            pass
        dqr = g.dq0[k].copy()
        if self.prev is not None:
            raw = (q - g.q0[k]) - self.prev
            self.dqf += (dt / 0.01) * (raw / dt - self.dqf)
        self.prev = q - g.q0[k]
        ref2 = dataclasses.replace(ref, q0=q, dq0=dqr + self.dqf)
        self.ref_out = ref2
        c = self.c
        tau = c.tau_P1 = c.P1.torques(st, ref2)
        if c.P2 is not None:
            tau = tau + c.P2.torques(st, ref2)
        if c.P3 is not None:
            tau = tau + c.P3.torques(st, ref2)
        c.ref = ref2
        return tau

opts = {}
args = []
for a in sys.argv[2:]:
    if a.startswith('@'):
        k_, v = a[1:].split('=')
        opts[k_] = float(v)
    else:
        args.append(a)
def hook(b): b.controller = Simple(b, opts)
cfg = compose(args)
out = R.run(cfg, sys.argv[1], on_built=hook)
print(sys.argv[1], out.get('status'), out.get('t_fall_s', out.get('fall_time_s')))
