r"""Slot names of every packed array the compiled kernels read or write: one home.

The kernels (:mod:`.characteristics`, :mod:`.upwind`, the control evaluators of
:mod:`singletrack.control.laws`, the physics mirror :mod:`._physics`) exchange flat
``float64``/``int64`` arrays with the driver (:mod:`singletrack.simulation`). Every slot of
every such array is named here, and every packer, kernel and reader uses the names. Numba
reads module-level integers as compile-time constants, so ``ph[b + AX_SB0]`` compiles to the
same code as ``ph[b + 2]``.

A leaf module: it imports nothing from the package.

Arrays described here
---------------------
* physics vector ``phys`` (:func:`~singletrack.schemes._physics.pack_physics`): one block of
  :data:`AX` slots per axle (``AX_*``, offset ``AX * i``), then the vehicle block at
  :data:`VEH` (``VEH_*``, absolute); friction laws and pressures carry a kind code
  (``LAW_*``, ``PRESSURE_*``);
* input vector ``inp`` of an open-loop profile (``INP_*``, kind codes ``PROFILE_*``);
* control vector ``ctrl`` of the delayed state feedback ``eq:controlLwX`` (``CT_*``);
* divergence bounds (``BOUND_*``), delay history info (``HIST_*``);
* record columns of the time series (``REC_*``, :data:`NREC`), record counters
  (``OUT_*``, ``ZOUT_*``);
* run status (``ST_*`` slots, ``STATUS_*`` codes with :data:`STATUS_MESSAGES`, quantities
  ``QTY_*`` with :data:`QUANTITIES`; fault values ``FAULT_*``);
* event flags (``EV_*``, a bit field);
* per-axle kernel scratch shared by the schemes: functionals ``FUN_*`` and axle terms
  ``TERM_*``; the characteristics lattice: ring pointers ``RING_*``, break marks ``BRK_*``,
  weight kinds ``W_*``.
"""

from __future__ import annotations

from typing import NamedTuple

# ------------------------------------------------------------------------------------------
# physics vector (per axle i at offset AX * i, vehicle block at VEH)
# ------------------------------------------------------------------------------------------

#: slots per axle block
AX = 24
#: offset of the vehicle block
VEH = 48
#: length of the physics vector
NPHYS = 64

AX_C = 0            #: transport rate c = v_x / L [1/s]
AX_FZ = 1           #: normal load F_z [N]
AX_SB0 = 2          #: σ̄0 (normalized bristle stiffness)
AX_SB1 = 3          #: σ̄1 (normalized bristle damping)
AX_SB2 = 4          #: σ̄2 (normalized viscous friction)
AX_PSI = 5          #: ψ, carcass coupling (0 for the rigid carcass)
AX_PHI = 6          #: φ of the flexible source 2φα (``Eq:PDEzFlex``)
AX_FLEXIBLE = 7     #: 1.0 flexible carcass, 0.0 rigid
AX_EPS = 8          #: ε of |α|_ε = sqrt(α² + ε)
AX_P1 = 9           #: p(1), the pressure at the trailing edge
AX_MU = 10          #: friction law μ: block of NLAW slots (LAW_*)
AX_G = 15           #: friction law g: block of NLAW slots (LAW_*)
AX_PRESSURE = 20    #: pressure kind code (PRESSURE_*)
AX_PRESSURE_PARAM = 21   #: decay λ (exponential) or the registered callable id (Python)
AX_PRESSURE_FACTOR = 22  #: scale factor of a scaled built-in pressure

#: slots of a friction-law block: kind code and four parameters
NLAW = 5
LAW_KIND = 0        #: LAW_CONSTANT, LAW_STRIBECK or LAW_PYTHON
LAW_P1 = 1          #: μ (constant), μ_c (Stribeck) or the registered callable id (Python)
LAW_P2 = 2          #: μ_s (Stribeck)
LAW_P3 = 3          #: v_S [m/s] (Stribeck)
LAW_P4 = 4          #: δ (Stribeck exponent)

#: friction-law kind codes (as returned by ``FrictionLaw.kernel_params``)
LAW_CONSTANT = 0
LAW_STRIBECK = 1
LAW_PYTHON = -1

#: pressure kind codes
PRESSURE_UNIFORM = 0
PRESSURE_EXPONENTIAL = 1
PRESSURE_PARABOLIC = 2
PRESSURE_PYTHON = -1

VEH_M = VEH + 0       #: mass m [kg]
VEH_IZ = VEH + 1      #: yaw inertia I_z [kg m²]
VEH_L1 = VEH + 2      #: front axle distance l1 [m]
VEH_L2 = VEH + 3      #: rear axle distance l2 [m]
VEH_CHI = VEH + 4     #: χ (1 all-wheel steering, 0 front only)
VEH_VX = VEH + 5      #: longitudinal speed v_x [m/s]
VEH_FROZEN = VEH + 6  #: 1.0 holds X fixed (tire test rig)

# ------------------------------------------------------------------------------------------
# open-loop input vector
# ------------------------------------------------------------------------------------------

#: length of the input vector
NINP = 10
INP_KIND = 0       #: profile kind code (PROFILE_*)
INP_DELTA1 = 1     #: δ1 value or amplitude [rad]
INP_DELTA2 = 2     #: δ2 value or amplitude [rad]
INP_T0 = 3         #: start time [s]
INP_FREQUENCY = 4  #: sine frequency [Hz]
INP_RATE = 5       #: ramp rate [rad/s]
INP_PYID = 6       #: registered callable id (Python profile)
INP_DURATION = 7   #: ramp duration [s]
INP_FREQUENCY2 = 8  #: end frequency of a swept sine [Hz]
INP_DWELL = 9      #: dwell of the sine with dwell [s]

#: profile kind codes
PROFILE_CONSTANT = 0
PROFILE_STEP = 1
PROFILE_SINE = 2
PROFILE_RAMP = 3
PROFILE_TABLE = 4
PROFILE_SINE_PERIOD = 5  #: one sine period (ISO 7401 single sine)
PROFILE_SINE_DWELL = 6   #: FMVSS 126 sine with dwell
PROFILE_SWEPT_SINE = 7   #: linear swept sine (ISO 7401 continuous sinusoidal, swept)
PROFILE_PULSE = 8        #: triangular pulse (ISO 7401 pulse input)
PROFILE_PYTHON = -1

# ------------------------------------------------------------------------------------------
# control vector: U = sat(U_ol + F (X(t − δ_U) − X*)) (eq:controlLwX)
# ------------------------------------------------------------------------------------------

#: length of the control vector
NCTRL = 22
CT_ON = 0        #: 1.0 with state feedback, 0.0 open loop
CT_F11 = 1       #: gain F, row-major: F11 [rad/rad]
CT_F12 = 2       #: F12 [rad·s/rad]
CT_F21 = 3       #: F21 [rad/rad]
CT_F22 = 4       #: F22 [rad·s/rad]
CT_BETA_STAR = 5  #: target β* [rad] (also the norm's X*)
CT_R_STAR = 6     #: target r* [rad/s]
CT_DELAY = 9      #: input delay δ_U [s]
CT_HOLD = 10      #: 1.0 uses the held X0 before δ_U, 0.0 zero feedback (delay_initial)
CT_SAT = 11       #: saturation |δ_i| ≤ value [rad]; 0.0 none
CT_BETA0 = 12     #: initial state β0 [rad] (held before δ_U)
CT_R0 = 13        #: initial state r0 [rad/s]
CT_OBS = 16       #: OBS_ESTIMATE: the feedback uses the estimate below instead of X(t − δ_U); OBS_COMMAND: the command
CT_XHAT_BETA = 17  #: delayed estimate β̂ [rad] (absolute), set by the driver at each sensor sample
CT_XHAT_R = 18     #: delayed estimate r̂ [rad/s] (absolute)
CT_XHAT_USE = 19   #: 1.0 the estimate (or command) acts, 0.0 no feedback yet (before δ_U, delay_initial "zero")
#: CT_OBS of an observer: F (x̂ − X*) is fed back
OBS_ESTIMATE = 1.0
#: CT_OBS of a dynamic controller: the driver sets its delayed command δU itself in CT_CMD_*
OBS_COMMAND = 2.0
CT_CMD_DELTA1 = 20  #: the delayed command δU₁ [rad] of a dynamic controller (CT_OBS = OBS_COMMAND)
CT_CMD_DELTA2 = 21  #: its δU₂ [rad]

# ------------------------------------------------------------------------------------------
# bounds and delay history
# ------------------------------------------------------------------------------------------

#: length of the bounds vector
NBOUND = 3
BOUND_BETA = 0   #: |β| bound [rad]
BOUND_R = 1      #: |r| bound [rad/s]
BOUND_Z = 2      #: |z| bound [-]

#: history info (int64): ring start, count, capacity, last interpolation interval
NHIST = 4
HIST_START = 0
HIST_COUNT = 1
HIST_CAP = 2
HIST_LAST = 3

# ------------------------------------------------------------------------------------------
# records
# ------------------------------------------------------------------------------------------

REC_BETA = 0       #: β [rad]
REC_R = 1          #: r [rad/s]
REC_DELTA1 = 2     #: δ1 [rad] (right limit)
REC_DELTA2 = 3     #: δ2 [rad]
REC_FY1 = 4        #: front axle force F_y1 [N] (eq:Fi)
REC_FY2 = 5        #: rear axle force F_y2 [N]
REC_ALPHA1 = 6     #: front slip angle α1 [rad] (eq:slipAngles)
REC_ALPHA2 = 7     #: rear slip angle α2 [rad]
REC_NORM = 8       #: ‖(X − X*, z_δ)‖ (eq:ODeredudec2)
REC_Z1_FRONT = 9   #: z1(1, t)
REC_Z1_REAR = 10   #: z2(1, t)
# ψ, X, Y: columns of the result (CSV, netCDF), derived from β, r, v_x by SimulationResult.path on
# first use; the kernels and the driver leave these three slots of the rows at 0
REC_PSI = 11       #: heading ψ [rad] (ψ' = r)
REC_XPATH = 12     #: CG path X [m] (X' = v_x(cos ψ − β sin ψ))
REC_YPATH = 13     #: CG path Y [m] (Y' = v_x(sin ψ + β cos ψ)): lateral displacement
REC_BETA_HAT = 14  #: observer estimate β̂ [rad] (filled by the driver; β itself without an observer)
REC_R_HAT = 15     #: observer estimate r̂ [rad/s]
REC_ERR_BETA = 16  #: estimation error β̂ − β [rad]
REC_ERR_R = 17     #: estimation error r̂ − r [rad/s]
#: number of record columns
NREC = 18
#: column names, in slot order (the CSV header after ``t``)
REC_COLUMNS = ("beta", "r", "delta1", "delta2", "Fy1", "Fy2", "alpha1", "alpha2", "norm", "z1_front", "z1_rear",
               "psi", "x_path", "y_path", "beta_hat", "r_hat", "error_beta", "error_r")
#: column groups of :class:`~singletrack.results.SimulationResult`
REC_X = slice(REC_BETA, REC_R + 1)
REC_U = slice(REC_DELTA1, REC_DELTA2 + 1)
REC_FY = slice(REC_FY1, REC_FY2 + 1)
REC_ALPHA = slice(REC_ALPHA1, REC_ALPHA2 + 1)
REC_Z1 = slice(REC_Z1_FRONT, REC_Z1_REAR + 1)
REC_PATH = slice(REC_PSI, REC_YPATH + 1)
REC_X_HAT = slice(REC_BETA_HAT, REC_R_HAT + 1)
REC_ERR = slice(REC_ERR_BETA, REC_ERR_R + 1)

#: time-series counters (int64): rows written, 1 if the last row is the last good step of a stopped run
NOUT = 2
OUT_COUNT = 0
OUT_STOPPED = 1
#: profile counter (int64): snapshots written
NZOUT = 1
ZOUT_COUNT = 0

# ------------------------------------------------------------------------------------------
# status
# ------------------------------------------------------------------------------------------

#: status vector (int64)
NSTATUS = 4
ST_CODE = 0        #: STATUS_* code
ST_WHAT = 1        #: QTY_* code of the quantity that failed
ST_STEPS = 2       #: steps taken
ST_IRREGULAR = 3   #: steps with on-the-fly weights (characteristics)

#: fault vector (float64)
NFAULT = 4
FAULT_TIME = 0     #: time of the failure [s]
FAULT_VALUE = 1    #: value that crossed its bound

STATUS_COMPLETED = 0
#: success with a note: a stop rule of the run API ended the run before t_end (never set by a kernel)
STATUS_STOPPED = 1
STATUS_NONFINITE = -1
STATUS_BOUND = -2
STATUS_WINDOW = -3
STATUS_INTERRUPTED = -4


class Status(NamedTuple):
    """One status code: a short summary and the message template the driver formats.

    The template's fields are ``t_end`` [s], ``t`` (time of the failure or of the stop) [s],
    ``last`` (last good step) [s], ``value`` (the value that crossed its bound), ``name``,
    ``what`` and ``key`` (of the quantity, :data:`QUANTITIES`), and ``rule`` (the name of the
    stop rule that ended the run).
    """

    summary: str
    template: str


#: status code -> (summary, message template); success is code >= 0 (scipy style: > 0 is success
#: with a note)
STATUS = {
    STATUS_COMPLETED: Status("completed", "completed: t_end = {t_end:g} s reached"),
    STATUS_STOPPED: Status(
        "stopped by a stop rule",
        "stopped at t = {t:.6g} s by the stop rule {rule!r} (t_end = {t_end:g} s not reached); results are "
        "kept up to that time"),
    STATUS_NONFINITE: Status(
        "stopped: non-finite value",
        "stopped at t = {t:.6g} s: {what} became non-finite (NaN or inf); results are kept up to the last "
        "good step, t = {last:.6g} s. Try a smaller dt or check the parameters"),
    STATUS_BOUND: Status(
        "stopped: state beyond the configured bounds",
        "stopped at t = {t:.6g} s: |{name}| = {value:.4g} exceeds the bound {key}; {what} diverged. Results "
        "are kept up to the last good step, t = {last:.6g} s. Raise {key} to follow the divergence further"),
    STATUS_WINDOW: Status(
        "stopped: internal discretization error",
        "stopped at t = {t:.6g} s: internal error of the scheme's bristle window ({what}); please report it"),
    STATUS_INTERRUPTED: Status(
        "interrupted by the user",
        "interrupted by the user at t ≈ {last:.6g} s; results are kept up to that time"),
}
#: status code -> short summary (a view of :data:`STATUS`)
STATUS_MESSAGES = {code: s.summary for code, s in STATUS.items()}

QTY_BETA = 1
QTY_R = 2
QTY_Z1 = 3       #: front bristle deflection; the rear one is QTY_Z1 + 1
QTY_Z2 = 4
QTY_FORCE = 5
QTY_BETA_HAT = 6  #: the observer's sideslip estimate β̂ (output feedback, control.sampled)
QTY_R_HAT = 7     #: the observer's yaw-rate estimate r̂


class Quantity(NamedTuple):
    """A quantity a run can fail on: short name, words, and the config key of its bound."""

    name: str
    what: str
    key: str | None


#: QTY_* code -> the quantity (status messages)
QUANTITIES = {
    QTY_BETA: Quantity("beta", "the sideslip angle β [rad]", "simulation.bound_beta"),
    QTY_R: Quantity("r", "the yaw rate r [rad/s]", "simulation.bound_r"),
    QTY_Z1: Quantity("z1", "the front bristle deflection z1", "simulation.bound_z"),
    QTY_Z2: Quantity("z2", "the rear bristle deflection z2", "simulation.bound_z"),
    QTY_FORCE: Quantity("force", "the axle forces / state derivative", None),
    QTY_BETA_HAT: Quantity("beta_hat", "the observer's sideslip estimate β̂ [rad]", "simulation.bound_beta"),
    QTY_R_HAT: Quantity("r_hat", "the observer's yaw-rate estimate r̂ [rad/s]", "simulation.bound_r"),
}
#: the quantity of an unknown code
QTY_UNKNOWN = Quantity("state", "the state", None)

# ------------------------------------------------------------------------------------------
# events (bit field)
# ------------------------------------------------------------------------------------------

EV_OUTPUT = 1   #: record the time series
EV_ZOUT = 2     #: record the bristle profiles z(ξ, t)
EV_BREAK = 4    #: the input has a jump or a kink: step boundary, and a characteristic break
EV_JUMP = 8     #: the input jumps: the state derivative has left and right limits
EV_SPLIT = 16   #: a scheme-internal step boundary (e.g. a profile jump leaving the patch)

# ------------------------------------------------------------------------------------------
# kernel scratch shared by the schemes
# ------------------------------------------------------------------------------------------

#: functionals of one axle's profile, fun[i, FUN_*]
NFUN = 3
FUN_PZ = 0      #: ∫ p̄ z dξ
FUN_PDPZ = 1    #: ∫ p̄' z dξ
FUN_Z1 = 2      #: z(1)

#: axle terms, terms[i, TERM_*] (``Eq:PDEz``, ``eq:Fi``)
NTERM = 4
TERM_A = 0      #: relaxation a(α)
TERM_GAMMA = 1  #: source γ
TERM_FY = 2     #: force F_y
TERM_K = 3      #: steady-profile amplitude k = 2μα/g

# characteristics: bristle ring pointers (int64, per axle)
NRING = 4
RING_TAIL = 0   #: oldest bristle kept
RING_HEAD = 1   #: newest bristle (entered last)
RING_BREAK = 2  #: newest marked bristle (a break within reach while head − break < window)

# characteristics: break marks of a bristle (int8)
BRK_NONE = 0
BRK_KINK = 1    #: node shared by the segments on both sides
BRK_JUMP = 2    #: this newer bristle ends its segment, the next older one starts the next

# characteristics: kinds of regular-lattice weights W[i, θ, W_*, m]; sums S[i, θ, W_*] (first three)
NW = 4
W_P = 0         #: p̄-weighted quadrature (∫ p̄ z)
W_DP = 1        #: p̄'-weighted quadrature (∫ p̄' z)
W_Z1 = 2        #: interpolation at ξ = 1 (z(1))
W_GEOM = 3      #: plain quadrature (the norm)

# characteristics: dot products of one axle, d[DOT_*] = (Σ w_p Z, Σ w_p, Σ w_dp Z, Σ w_dp, Σ w_z Z, Σ w_z)
NDOT = 6
DOT_PZ = 0
DOT_P = 1
DOT_DPZ = 2
DOT_DP = 3
DOT_Z1Z = 4
DOT_Z1 = 5
