"""Runs: :mod:`.build` (the one place the config is unpacked), :mod:`.loop` (THE 1 kHz loop),
:mod:`.run` (a biped run), :mod:`.toy` (episodes of the reduced balance plant),
:mod:`.nominal` (the nominal gait recorded without physics), :mod:`.gaitcache`.

Import the modules themselves (``from bipedrl.experiment.run import run``): this package
imports nothing, so reading one module does not load the simulator.
"""
