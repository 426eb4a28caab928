# The paper's quasi-horizontal ground: γ1 = 3° longitudinal, γ2 = 2° lateral.
slope_x_deg: 3.0
slope_y_deg: 2.0
