slope_x_deg: 0.0
slope_y_deg: 0.0
