"""The paper's printed numbers, typed from Li et al. (2022), in one place.

    PAPER_TABLE1["TSO-MPC"]["fod"]         # 0.06455, Table 1
    PAPER_TABLE2["TSO-MPC"]["ITSE"]        # 8.38e-05, Table 2
    TABLE1_CONTROLLERS                     # Table 1's columns: name -> (controller kind, optimizer)

Nothing here is computed: these are the values the reproduction is checked against
(:mod:`tsompc.tuning`, :mod:`tsompc.readings`) and the coefficients the paper prints for its
experiments (Eq 9's ``eta``, Eq 12's Fourier coefficients).  The module imports nothing
from the package, so that every other module can use it.
"""

from __future__ import annotations

__all__ = ["TABLE1_CONTROLLERS", "PAPER_TABLE1_CTC", "PAPER_TABLE1_MPC", "PAPER_TABLE1", "PAPER_TRIAL_AND_ERROR",
           "PAPER_TABLE2", "PAPER_FOURIER", "ETA"]

#: The six controllers of Table 1, in its column order: name -> (controller kind, optimizer).
TABLE1_CONTROLLERS = {
    "GWO-CTC": ("ctc", "gwo"),
    "HHO-CTC": ("ctc", "hho"),
    "MO-CTC": ("ctc", "mo"),
    "SBO-CTC": ("ctc", "sbo"),
    "TSO-CTC": ("ctc", "tso"),
    "TSO-MPC": ("mpc", "tso"),
}

#: The CTC columns of the paper's Table 1, typed from the paper: the gains under the
#: names Table 1 prints (``kp1, kd1, kp2, kd2``), the FoD (mean and standard
#: deviation of six trials), the settling times (s) and maximum overshoots (%) of
#: links 1 and 2.  (TSO-CTC prints the same kd for both links.)
PAPER_TABLE1_CTC = {
    "GWO-CTC": {"kp1": 11.2297, "kd1": 49.5653, "kp2": 11.0395, "kd2": 48.3801,
                "fod": 0.10401, "fod_std": 0.00675, "settling_time": (0.5, 0.5),
                "overshoot": (1.89468, 1.99610)},
    "HHO-CTC": {"kp1": 8.1915, "kd1": 26.5169, "kp2": 11.9300, "kd2": 49.8765,
                "fod": 0.12794, "fod_std": 0.00379, "settling_time": (0.69, 0.55),
                "overshoot": (1.85569, 0.86986)},
    "MO-CTC": {"kp1": 9.5640, "kd1": 35.9166, "kp2": 10.0813, "kd2": 40.3256,
               "fod": 0.11343, "fod_std": 0.00711, "settling_time": (0.59, 0.55),
               "overshoot": (1.83179, 1.95880)},
    "SBO-CTC": {"kp1": 8.88092, "kd1": 30.9013, "kp2": 9.80207, "kd2": 37.4771,
                "fod": 0.1222, "fod_std": 0.00703, "settling_time": (0.64, 0.59),
                "overshoot": (1.78839, 1.77093)},
    "TSO-CTC": {"kp1": 11.1218, "kd1": 48.9795, "kp2": 11.164, "kd2": 48.9795,
                "fod": 0.10386, "fod_std": 0.00383, "settling_time": (0.5, 0.5),
                "overshoot": (1.97104, 1.89138)},
}
#: Table 1's TSO-MPC column, typed from the paper (weights under the printed names).
PAPER_TABLE1_MPC = {"TSO-MPC": {"Q1": 0.1010, "Q2": 50.0, "R1": 0.0, "R2": 0.0, "fod": 0.06455,
                                "fod_std": 0.00332, "settling_time": (0.19, 0.19), "overshoot": (0.0, 0.0)}}
#: Table 1, all six columns, in its order.
PAPER_TABLE1 = {**PAPER_TABLE1_CTC, **PAPER_TABLE1_MPC}
#: The trial-and-error point of §4.1 and the FoD the paper reports for it.
PAPER_TRIAL_AND_ERROR = {"Q1": 0.1, "Q2": 50.0, "R1": 0.0, "R2": 0.0, "fod": 0.06952}
#: Table 2, typed from the paper.
PAPER_TABLE2 = {
    "GWO-CTC": {"IAE": 0.45338, "ITAE": 0.07620, "ISE": 0.28802, "ITSE": 0.00486},
    "HHO-CTC": {"IAE": 0.45337, "ITAE": 0.07666, "ISE": 0.29004, "ITSE": 0.00492},
    "MO-CTC": {"IAE": 0.45337, "ITAE": 0.076198, "ISE": 0.28802, "ITSE": 0.00486},
    "SBO-CTC": {"IAE": 0.50303, "ITAE": 0.09532, "ISE": 0.31247, "ITSE": 0.00700},
    "TSO-CTC": {"IAE": 0.45561, "ITAE": 0.08517, "ISE": 0.29497, "ITSE": 0.00500},
    "TSO-MPC": {"IAE": 0.11608, "ITAE": 0.00561, "ISE": 0.06850, "ITSE": 8.38e-05},
}
#: The coefficients of Eq 12 (§4.3): five harmonics, fundamental 0.5 rad/s, offsets q0.
PAPER_FOURIER = {
    "a": [[0.156, -0.478, 0.078, -0.388, -0.070], [0.064, -0.335, 0.451, 0.292, 0.746]],
    "b": [[0.088, 0.253, -0.207, 0.549, 0.150], [-0.125, 0.292, -0.369, 0.557, 0.564]],
    "q0": [0.168, 0.193],
    "wf": 0.5,
}
#: The exponential factor of Eq 9: e^-0.6932 = 0.49997, both weights are 1/2 to 4 decimals.
ETA = 0.6932
