# windIO with the list form of layouts and the turbine in a separate file (!include).
name: list form
wind_farm:
  name: list-form farm
  layouts:
    - coordinates:
        x: [0.0, 800.0]
        y: [0.0, 0.0]
  turbines: !include windio_turbine.yaml
