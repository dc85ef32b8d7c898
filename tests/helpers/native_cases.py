"""The native FMUs' shared case tables: the bad parameters and the failing steps that every
platform and FMI version must refuse as hosm_core does (tests/test_native_equal.py, and
tests/test_native_platforms.py on the other platforms' binaries), and the FMI 2.0 functions
every native FMU exports (tests/test_native_fmi.py, tests/test_native_platforms.py).
"""
import math

NAN, INF = math.nan, math.inf

#: (model, parameters): the table's checks, every rule the models' setups add, and the Python
#: arithmetic errors (OverflowError of x ** y) that the C code reproduces
BAD_PARAMETERS = [
    ("HosmController", {"r": 0}), ("HosmController", {"r": 9}),
    ("HosmController", {"law": 2}), ("HosmController", {"law": -1}),
    ("HosmController", {"alpha": 0.0}), ("HosmController", {"alpha": NAN}),
    ("HosmController", {"alpha": -INF}), ("HosmController", {"p": -1.0}),
    ("HosmController", {"p": NAN}), ("HosmController", {"beta_3": -0.5}),
    ("HosmController", {"beta_1": NAN}), ("HosmController", {"cascade_mu_7": -1e-300}),
    ("HosmController", {"cascade_lambda_4": INF}), ("HosmController", {"lambda_time": 0.0}),
    ("HosmController", {"lambda_time": -2.0}), ("HosmController", {"lambda_time": NAN}),
    ("HosmController", {"r": 1, "discrete_delta": True}),
    ("HosmController", {"law": 1, "discrete_delta": True}),
    ("HosmController", {"r": 3, "control_integrators": 3}),
    ("HosmController", {"control_integrators": -1}),
    ("HosmController", {"derivative_source": 2}), ("HosmController", {"t_enable": NAN}),
    ("HosmController", {"differentiator": 3}), ("HosmController", {"discretization": 7}),
    ("HosmController", {"filtering_order": 4}),            # checked whatever the differentiator
    ("HosmController", {"differentiator": 2, "filtering_order": -1}),
    ("HosmController", {"differentiator": 0, "discretization": 2, "filtering_order": 2}),
    ("HosmController", {"differentiator_gain": 0.0}),
    ("HosmController", {"differentiator_gain": INF}),
    ("HosmController", {"differentiator_order": 8}),
    ("HosmController", {"r": 4, "differentiator_order": 1}),
    ("HosmController", {"r": 4, "discrete_delta": True, "differentiator_order": 1}),
    ("HosmController", {"lambda_time": 1e200}),            # lambda ** r overflows
    ("HosmController", {"lambda_time": 1e-200}),           # lambda ** -j overflows
    ("HosmController", {"alpha": 1e-320}),                 # subnormal, allowed
    ("HosmController", {"law_discretization": 1}),         # the implicit law without g_n
    ("HosmController", {"law_discretization": 2}),
    ("HosmController", {"input_gain": -1.0}),
    ("HosmController", {"implicit_pole": 1.0}), ("HosmController", {"implicit_pole": -0.25}),
    ("HosmController", {"implicit_pole": INF}),
    ("HosmController", {"law_discretization": 1, "input_gain": 1.0, "implicit_pole": 1.5}),
    ("HosmController", {"law_discretization": 1, "input_gain": NAN}),
    ("KinematicCar", {"v": NAN}), ("KinematicCar", {"l": 0.0}), ("KinematicCar", {"l": -1.0}),
    ("KinematicCar", {"path_amplitude": INF}), ("KinematicCar", {"path_wavenumber": NAN}),
    ("KinematicCar", {"path_offset": -INF}), ("KinematicCar", {"x0": NAN}),
    ("KinematicCar", {"y0": INF}), ("KinematicCar", {"phi0": NAN}),
    ("KinematicCar", {"theta0": NAN}), ("KinematicCar", {"solver": 2}),
    ("KinematicCar", {"solver": -1}), ("KinematicCar", {"substeps": 0}),
    ("KinematicCar", {"substeps": 1000001}),
    ("KinematicCar", {"v": 1e200}),                        # v ** 3 overflows in sigma'''
    ("KinematicCar", {"path_wavenumber": 1e200}),          # w ** 2 overflows in g''
    ("IntegratorChain", {"n": 0}), ("IntegratorChain", {"n": 9}),
    ("IntegratorChain", {"n": 3, "x0_5": 1.0}), ("IntegratorChain", {"n": 3, "x0_3": NAN}),
    ("IntegratorChain", {"x0_1": NAN}), ("IntegratorChain", {"reference": 2}),
    ("IntegratorChain", {"disturbance_amplitude": NAN}),
    ("IntegratorChain", {"disturbance_frequency": -1.0}),
    ("IntegratorChain", {"disturbance_frequency": INF}),
    ("IntegratorChain", {"disturbance_amplitude": 1.0, "disturbance_frequency": 1e-300}),
    ("IntegratorChain", {"noise_amplitude": -1.0}), ("IntegratorChain", {"noise_seed": -1}),
    ("KinematicCar", {"noise_amplitude": NAN}), ("KinematicCar", {"noise_seed": -5, "l": 0.0}),
    ("HosmController", {"discretization": 2}),             # implicit with the cascade
    ("HosmController", {"discretization": 3, "differentiator": 1}),
    ("RobustDifferentiator", {"order": 0}), ("RobustDifferentiator", {"order": 8}),
    ("RobustDifferentiator", {"L": 0.0}), ("RobustDifferentiator", {"L": NAN}),
    ("RobustDifferentiator", {"discretization": 3}),
    ("LinearPlant", {"n": 0}), ("LinearPlant", {"n": 9}), ("LinearPlant", {"A_2_1": NAN}),
    ("LinearPlant", {"n": 3, "A_3_3": INF}), ("LinearPlant", {"B_1": -INF}),
    ("LinearPlant", {"C_2": NAN}), ("LinearPlant", {"x0_2": INF}),
    ("LinearPlant", {"B_2": 0.0}), ("LinearPlant", {"C_1": 0.0}),
    ("LinearPlant", {"A_1_2": 0.0}),                        # no relative degree
    ("LinearPlant", {"n": 3, "A_1_2": 1e300, "A_2_3": 1e300, "B_2": 0.0, "B_3": 1.0}),
    ("LinearPlant", {"d_amplitude_3": NAN}), ("LinearPlant", {"d_frequency_2": -1.0}),
    ("LinearPlant", {"d_phase_1": INF}), ("LinearPlant", {"ref_frequency_3": -0.5}),
    ("LinearPlant", {"ref_amplitude_1": 1e300, "ref_frequency_1": 1e10}),  # output -inf
    ("LinearPlant", {"A_1_1": 1e300}),                      # C A^2 x = inf * 0: output nan
    ("LinearPlant", {"A_4_4": NAN, "B_8": INF}),            # beyond n: unused, still checked
    ("RobustDifferentiator", {"filtering_order": 4}),
    ("RobustDifferentiator", {"filtering_order": -1, "discretization": 5}),
    ("HosmController", {"differentiator_gain": 1.7e308}),  # the cascade's 1.1 L overflows
]


#: (model, parameters, step size, input sequence per step): a step fails, with a message
BAD_STEPS = [
    ("HosmController", {}, 1.0, [{"sigma": 1.0}, {"sigma": NAN}]),
    ("HosmController", {}, 1.0, [{"sigma": 1.0}, {"sigma": -INF}]),
    ("HosmController", {"derivative_source": 1}, 1.0,
     [{"sigma": 1.0, "sigma_d1": 0.5, "sigma_d2": 0.1},
      {"sigma": 1.0, "sigma_d1": 0.5, "sigma_d2": INF}]),
    ("HosmController", {"r": 3, "control_integrators": 2}, 1e200,
     [{"sigma": 1.0}]),                                     # tau ** 2 overflows
    ("KinematicCar", {}, 1.0, [{"u": 0.1}, {"u": NAN}]),
    ("KinematicCar", {}, 1.0, [{"u": 1e308}, {"u": 1e308}, {"u": 1e308}]),
    ("KinematicCar", {"solver": 1}, 1.0, [{"u": 1e308}, {"u": 1e308}, {"u": 1e308}]),
    ("IntegratorChain", {}, 1.0, [{"u": 0.1}, {"u": INF}]),
    ("IntegratorChain", {"n": 3}, 1e150, [{"u": 1.0}]),   # tau ** 3 overflows
    ("HosmController", {"differentiator": 1, "discretization": 2}, 1e-200,
     [{"sigma": 1.0}]),                                     # L tau^(n+1) below 1e-300
    ("RobustDifferentiator", {"discretization": 2}, 1e120, [{"f": 1.0, "w": 0.0}]),
    ("RobustDifferentiator", {}, 1.0, [{"f": 1.0, "w": 0.0}, {"f": NAN, "w": 0.0}]),
    ("RobustDifferentiator", {}, 1.0, [{"f": 1.0, "w": 2.0}, {"f": 1.0, "w": INF}]),
    ("LinearPlant", {}, 1.0, [{"u": 0.1}, {"u": NAN}]),
    ("LinearPlant", {"A_2_2": 0.2}, 1e4, [{"u": 1.0}]),    # e^(A tau) overflows
    ("LinearPlant", {"A_1_1": 1e300, "C_1": 0.0, "C_2": 1.0}, 1e10,
     [{"u": 1.0}]),                                         # ||M tau|| = inf
    ("LinearPlant", {"A_1_1": 300.0}, 1.0, [{"u": 1.0}] * 4),  # the state overflows
    ("LinearPlant", {"C_1": 0.0, "C_2": 1.0, "ref_amplitude_1": 1.0,
                     "ref_frequency_1": 1e200}, 1e110,
     [{"u": 1.0}] * 2),                                     # sin(inf): math domain error
]


#: the FMI 2.0 functions of a co-simulation FMU
FMI2_CS = {
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
    "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal",
    "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal", "fmi2SetInteger",
    "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
    "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate", "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives", "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus",
    "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus",
    "fmi2GetStringStatus"}
