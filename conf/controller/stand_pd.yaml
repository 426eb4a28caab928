# Stand-in controller: joint PD + gravity compensation (until computed torque, issue 5).
name: stand_pd
tracking: pd
gravity_compensation: true
