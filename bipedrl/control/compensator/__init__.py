"""P2, the compensator of dynamic reactions at the ZMP (Sect. 4.2).

* :class:`~.garic.GaricCompensator` — the modified GARIC actor–critic learner (AEN, ASN =
  ANFIS, SAM);
* :class:`~.pi.PICompensator` — the conventional PI of ΔM (the paper's ref. [27]), a baseline;
* :func:`~.distribute.distribute` — eq. 9 / eq. 10, from P_dr (2,) to joint torques (18,);
* :class:`~.term.Compensator` — the P2 term of the hybrid sum (ΔM, R → learner → joints);
* :mod:`.settings` — their config dataclasses.

Both compensators share ``step(dM, e, R, learn) -> P_dr (2,)``, ``reset_episode()`` and
``state_dict()`` / ``load_state_dict()`` (numpy arrays named as torch's state dict of a module,
so ``policy.pt`` is a torch file: :mod:`bipedrl.recording.policyfile`), and expose ``R_hat``,
``v``, ``sigma``. They are numpy and compiled kernels: no torch. Import them from their modules
(this package imports nothing eagerly).
"""
