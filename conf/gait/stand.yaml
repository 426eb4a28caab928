kind: stand
knee_bend: 0.0
