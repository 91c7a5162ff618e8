# A windIO plant file (written from the windIO plant schema): a 2 x 2 farm of IEA 15 MW turbines
# with a single-valued wind resource.
name: windio 2x2 demo
site:
  name: demo site
  boundaries:
    polygons:
      - x: [-500.0, 3000.0, 3000.0, -500.0]
        y: [-500.0, -500.0, 2000.0, 2000.0]
  energy_resource:
    name: steady westerly
    wind_resource:
      wind_direction: [270.0]
      wind_speed: [11.0]
      turbulence_intensity:
        data: [0.07]
        dims: [wind_speed]
      reference_height: 150.0
wind_farm:
  name: demo farm
  layouts:
    initial_layout:
      coordinates:
        x: [1000.0, 2200.0, 1000.0, 2200.0]
        y: [200.0, 200.0, 1400.0, 1400.0]
  turbine:
    name: IEA 15MW
    hub_height: 150.0
    rotor_diameter: 240.0
    performance:
      rated_power: 15.0e6
