# @package _global_
# Pushes on the walk in both directions (issue 27, item 4): flat_walk's 10 steps, an impulse at
# the trunk (0.3 m above its frame, spread over 50 ms) at phase 0 / 0.25 / 0.5 / 0.75 of step 3
# (0-based: the 4th footstep's swing, as robust_push_walk), 20 N·s sagittal and 10 N·s lateral,
# each with both signs: 16 walks per controller.
# `bipedrl run -m experiment=robust_push_signs controller=hybrid`; `bipedrl report` on the
# sweep folder lists each walk (completed / fell and when).
defaults:
  - override /gait: walk
  - override /contact: footpad
  - override /controller: hybrid
name: robust_push_signs
duration: 0.0
hydra:
  sweeper:
    params:
      disturbance.impulses: "\
        [{step:3,phase:0,impulse:[20,0,0],point:[0,0,0.3],duration:0.05}],\
        [{step:3,phase:0.25,impulse:[20,0,0],point:[0,0,0.3],duration:0.05}],\
        [{step:3,phase:0.5,impulse:[20,0,0],point:[0,0,0.3],duration:0.05}],\
        [{step:3,phase:0.75,impulse:[20,0,0],point:[0,0,0.3],duration:0.05}],\
        [{step:3,phase:0,impulse:[-20,0,0],point:[0,0,0.3],duration:0.05}],\
        [{step:3,phase:0.25,impulse:[-20,0,0],point:[0,0,0.3],duration:0.05}],\
        [{step:3,phase:0.5,impulse:[-20,0,0],point:[0,0,0.3],duration:0.05}],\
        [{step:3,phase:0.75,impulse:[-20,0,0],point:[0,0,0.3],duration:0.05}],\
        [{step:3,phase:0,impulse:[0,10,0],point:[0,0,0.3],duration:0.05}],\
        [{step:3,phase:0.25,impulse:[0,10,0],point:[0,0,0.3],duration:0.05}],\
        [{step:3,phase:0.5,impulse:[0,10,0],point:[0,0,0.3],duration:0.05}],\
        [{step:3,phase:0.75,impulse:[0,10,0],point:[0,0,0.3],duration:0.05}],\
        [{step:3,phase:0,impulse:[0,-10,0],point:[0,0,0.3],duration:0.05}],\
        [{step:3,phase:0.25,impulse:[0,-10,0],point:[0,0,0.3],duration:0.05}],\
        [{step:3,phase:0.5,impulse:[0,-10,0],point:[0,0,0.3],duration:0.05}],\
        [{step:3,phase:0.75,impulse:[0,-10,0],point:[0,0,0.3],duration:0.05}]"
