"""Scenario section of the rotor turbine model (``plant.turbines.model = "rotor"``).

Defaults are the NREL 5-MW reference turbine (Jonkman, Butterfield, Musial & Scott, "Definition
of a 5-MW Reference Wind Turbine for Offshore System Development", NREL/TP-500-38060, 2009):
Table 1-1 (rated 5 MW, rotor 126 m, rated rotor speed 12.1 rpm, gearbox 97:1), §5 (rotor inertia
38 759 236 kg m², generator inertia 534.116 kg m² about the high-speed shaft, generator
efficiency 94.4 %), §7 (region-2 torque constant 0.0255764 N m/rpm², pitch PI gains at zero pitch
K_P = 0.01882681 s, K_I = 0.008068634, gain-scheduling pitch 6.302336°, pitch rate limit 8°/s).
The converter lag is not in that report: 0.1 s, a typical closed-loop torque response of a
full converter. The aerodynamic tables come from :mod:`plant.rotor`.
"""

from __future__ import annotations

from wfdmpc.config.base import Section, field


class RotorConfig(Section):
    rotor_inertia_kgm2: float = field(38759236.0, doc="rotor inertia about the shaft",
                                      unit="kg m^2", gt=0.0, le=1e10)
    generator_inertia_kgm2: float = field(534.116, doc="generator inertia about the high-speed "
                                          "shaft", unit="kg m^2", ge=0.0, le=1e6)
    gearbox_ratio: float = field(97.0, doc="gearbox ratio n (generator / rotor speed)", gt=0.0,
                                 le=1000.0)
    rated_rotor_speed_rpm: float = field(12.1, doc="rated rotor speed (the pitch loop holds "
                                         "it)", unit="rpm", gt=0.0, le=100.0)
    min_rotor_speed_rpm: float = field(6.9, doc="lowest rotor speed", unit="rpm", ge=0.0,
                                       le=100.0)
    generator_efficiency: float = field(0.944, doc="generator efficiency", gt=0.0, le=1.0)
    optimal_torque_Nm_per_rpm2: float = field(
        0.0255764, doc="region-2 generator torque constant K (T_g = K ω_g², ω_g in rpm): the "
        "MPPT limit of the torque command", unit="N m/rpm^2", gt=0.0, le=10.0)
    converter_tau_s: float = field(0.1, doc="first-order lag of the generator torque behind "
                                   "its command (converter)", unit="s", gt=0.0, le=10.0)
    pitch_kp_s: float = field(0.01882681, doc="pitch PI proportional gain at zero pitch (rad "
                              "pitch per rad/s generator speed error)", unit="s", ge=0.0,
                              le=10.0)
    pitch_ki: float = field(0.008068634, doc="pitch PI integral gain at zero pitch (rad pitch "
                            "per rad generator speed error)", ge=0.0, le=10.0)
    pitch_schedule_deg: float = field(6.302336, doc="pitch at which the PI gains have halved "
                                      "(gain scheduling 1/(1 + β/β_K))", unit="deg", gt=0.0,
                                      le=90.0)
    pitch_rate_deg_per_s: float = field(8.0, doc="pitch rate limit", unit="deg/s", gt=0.0,
                                        le=100.0)
    substeps: int = field(20, doc="rotor integration substeps per plant step h (the flow speed "
                          "is held over the step)", ge=1, le=1000)
