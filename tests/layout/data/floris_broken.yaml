# Broken on purpose: layout_y has one entry fewer than layout_x.
farm:
  layout_x: [0.0, 630.0, 1260.0]
  layout_y: [0.0, 0.0]
  turbine_type: [nrel_5MW]
flow_field:
  wind_speeds: [8.0]
