"""All configuration in one place: the paper's numbers as defaults, each with its source.

"Paper" is Tamura and Kamegawa, Front. Robot. AI 10 (2023), doi 10.3389/frobt.2023.1138019.
Where the paper is silent the value is this project's choice; the comment says why.
Every dataclass is frozen so a config can be hashed, compared and used as a static jit argument.
"""

from __future__ import annotations

import dataclasses
import math

GRAVITY = 9.81  # m/s^2, MuJoCo's default |g|.


@dataclasses.dataclass(frozen=True)
class RobotConfig:
    """The snake robot of Sec. 2.1 (Figure 1)."""

    n_links: int = 15  # Sec. 2.1: 15 tactile sensors, one per link.
    joint_spacing: float = 0.09  # m, Sec. 2.1 "distance between joints".
    diameter: float = 0.09  # m, Sec. 2.1 (outer circumference of the tactile sensor).
    total_mass: float = 12.3  # kg, Sec. 2.1.
    joint_range_deg: float = 81.9  # deg, Sec. 2.1.1, limited by contact of adjacent links.
    max_torque: float = 8.4  # N m, Sec. 2.1.1.
    max_speed_deg: float = 360.0  # deg/s, Sec. 2.1.1.
    friction: float = 1.0  # Sec. 2.2: ODE's default, set on robot and floor.

    @property
    def n_joints(self) -> int:
        return self.n_links - 1

    @property
    def radius(self) -> float:
        return self.diameter / 2

    @property
    def length(self) -> float:
        """Total length, 1.35 m in Sec. 2.1."""
        return self.n_links * self.joint_spacing

    @property
    def link_mass(self) -> float:
        return self.total_mass / self.n_links

    @property
    def joint_range(self) -> float:
        """Joint range in radians (symmetric)."""
        return math.radians(self.joint_range_deg)

    @property
    def max_speed(self) -> float:
        """Joint speed limit in rad/s."""
        return math.radians(self.max_speed_deg)


@dataclasses.dataclass(frozen=True)
class ServoConfig:
    """Joint servo emulating CoppeliaSim 4.2's built-in position control (Sec. 2.1.1).

    CoppeliaSim with P = 1, I = D = 0 asks the joint motor for the velocity
    `P * error / dyn_dt`, clamped to the speed limit, and the ODE motor reaches it within one
    dynamics step using at most the torque limit. We build the same thing in MuJoCo as a
    torque-bounded velocity constraint: a fixed tendon `q_joint - q_ref` with frictionloss equal
    to the torque limit, where `q_ref` is a heavy reference DOF whose velocity is set to the
    commanded velocity each step. The constraint solver then finds the torque (never above the
    limit) that makes the joint follow the commanded velocity, like ODE's motor does.
    """

    p_gain: float = 1.0  # Sec. 2.1.1: p = 1.0, I = D = 0.
    # CoppeliaSim 4.2's default dynamics step (5 ms): the `dt` in its `error * P / dt`.
    control_dt: float = 0.005
    # Time constant of the soft velocity constraint (MuJoCo solreffriction); 2 x the 2 ms
    # physics step, the smallest MuJoCo treats as safe, so it is as stiff as ODE's motor allows.
    constraint_timeconst: float = 0.004
    # Inertia of each reference DOF: large against any joint-space inertia of the robot
    # (< 2 kg m^2), so the servo's reaction does not change the commanded velocity.
    reference_armature: float = 1.0e4


CAP_OVERFLOWS = ("diverged", "scored")  # sim.cap_overflow, floor.slots_overflow: what a run that lost a contact scores


@dataclasses.dataclass(frozen=True)
class FloorConfig:
    """The floor of Sec. 2.2: a field of spring-mass-damper blocks, or the hard floor.

    K = S E / L (Eq. 1) and C = 2 sqrt(M K) (critical damping, Sec. 2.2) are derived, so a
    stiffness sweep only changes `youngs_modulus`.
    """

    kind: str = "soft"  # "soft" (Sec. 2.2) or "hard" (Sec. 5.1: no vertical motion).
    youngs_modulus: float = 8.75e3  # Pa, Sec. 2.2 (a mattress, Inoue and Yamada 2016).
    thickness: float = 0.06  # m, L in Sec. 2.2; thickness at rest under gravity.
    block_area: float = 4.0e-4  # m^2, S in Sec. 2.2: one block's area seen from above (2 cm grid).
    block_mass: float = 8.54e-3  # kg, M in Sec. 2.2: the mass of one block.
    sphere_diameter: float = 0.02  # m, Sec. 2.2 (Figure 4): the sphere atop each block.
    friction: float = 1.0  # dimensionless, Sec. 2.2: the floor's sliding-friction coefficient.
    # Contact dimensionality of every robot-floor pair (MuJoCo's condim). 3, sliding friction
    # only, is what the paper's engine (ODE) does by default. 4 adds torsional friction, 6 also
    # rolling friction, with the two coefficients below (m; MuJoCo's defaults). Our addition: with
    # condim 3 a straight body rolls about its own axis on the hard floor without losing energy,
    # which a search exploits (docs/results.md, claim 1); condim 6 makes rolling cost.
    condim: int = 3
    torsional_friction: float = 0.005  # m; used when condim >= 4
    rolling_friction: float = 1.0e-4  # m; used when condim == 6
    # --- near-robot block pool (our choice; docs/design.md, "Soft floor") ---
    # Candidate cells per link: a window x window square of world cells around the link centre.
    # 9 cells (18 cm) covers every cell within R + r + margin of a 9 cm link at any yaw.
    window: int = 9
    # Block slots per link. Cells owned by a link and within reach are put in its slots,
    # nearest first; the count that did not fit is reported as `overflow` (tests keep it 0).
    slots_per_link: int = 36
    # What a rollout in which the slots dropped a contact with force scores (more cells touched a
    # link at rest than it has slots: PoolState.lost): "diverged" scores it f = inf like the
    # contact cap's overflow (Score.contact_overflow; sim.cap_overflow); "scored" scores every run
    # as simulated: the scores of every run saved under schema version 8 or older.
    slots_overflow: str = "diverged"
    # A cell joins the pool when its resting sphere is within R + r + capture_margin of the
    # link's axis, so a block is in place before the robot reaches it.
    capture_margin: float = 0.012

    def __post_init__(self):
        if self.kind not in ("soft", "hard"):
            raise ValueError(f"floor kind must be 'soft' or 'hard', got {self.kind!r}")
        for name in ("youngs_modulus", "thickness", "block_area", "block_mass", "sphere_diameter"):
            if not getattr(self, name) > 0:
                raise ValueError(f"floor {name} must be positive, got {getattr(self, name)}")
        if self.friction < 0:
            raise ValueError(f"floor friction must be >= 0, got {self.friction}")
        if self.condim not in (3, 4, 6):
            raise ValueError(f"floor condim must be 3, 4 or 6, got {self.condim}")
        if self.slots_overflow not in CAP_OVERFLOWS:
            raise ValueError(f"floor slots_overflow must be one of {CAP_OVERFLOWS}, got {self.slots_overflow!r}")
        for name in ("torsional_friction", "rolling_friction"):
            if getattr(self, name) < 0:
                raise ValueError(f"floor {name} must be >= 0, got {getattr(self, name)}")

    @property
    def cell_size(self) -> float:
        """Grid pitch: blocks are S = cell_size^2 squares laid without gaps (Sec. 2.2)."""
        return math.sqrt(self.block_area)

    @property
    def sphere_radius(self) -> float:
        return self.sphere_diameter / 2

    @property
    def spring_constant(self) -> float:
        """K = S E / L, Eq. 1 (58.33 N/m with the paper's numbers)."""
        return self.block_area * self.youngs_modulus / self.thickness

    @property
    def damping(self) -> float:
        """C = 2 sqrt(M K), critical damping (Sec. 2.2): 1.41 N s/m."""
        return 2.0 * math.sqrt(self.block_mass * self.spring_constant)

    @property
    def surface_height(self) -> float:
        """Height of the floor's top surface at rest: L, the thickness under gravity."""
        return self.thickness

    @property
    def ground_height(self) -> float:
        """The rigid ground the soft floor lies on, L below its surface (our choice: Sec. 2.2
        only says L is large enough for the deformation a lying robot causes). Without it a
        link pressed down by its servos went through the 6 cm of blocks and, once below their
        spheres, fell (a link 16 m down after 5 s of a searched gait)."""
        return self.surface_height - self.thickness


SOLVER_LOOPS = ("while", "unrolled_linesearch", "unrolled")  # SimConfig.solver_loop, newton.solve
# SimConfig.line_search: MJX's zoom, linesearch.exact_linesearch, or that search in one kernel
LINE_SEARCHES = ("zoom", "exact", "exact_fused")
SCHUR_SOLVES = ("cholesky", "fused")  # SimConfig.schur_solve: cho_factor/cho_solve, or cholesky_kernel
# What SimConfig's "auto" solver_loop, line_search and schur_solve become on each JAX backend:
# the fastest measured there, the same Newton iterates either way (tests/test_newton.py). On an
# H200 the soft step at batch 256 took 4.23 ms with MJX's loops, 4.05 with the exact line search,
# 3.56 with it unrolled; on an H100 2.76-2.85 ms with the sorted exact search and 2.46-2.47 with it
# in one kernel (docs/performance.md, the A/B table); on the CPU MJX's own are the faster. A
# backend not named keeps MJX's own.
AUTO_SOLVE = {"gpu": {"solver_loop": "unrolled", "line_search": "exact_fused", "schur_solve": "fused"}}
MJX_SOLVE = {"solver_loop": "while", "line_search": "zoom", "schur_solve": "cholesky"}


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """MuJoCo numerics (the paper used CoppeliaSim + ODE; these are our choices)."""

    timestep: float = 0.002  # s; halving it changes results < 5% (tests/test_floor.py).
    # Newton: with CG (8 iterations) the unconverged contact forces made the same individual
    # diverge between a batch of 1 and of 8 within 10 steps (tactile 15 N apart), a sensitivity
    # the GA would see as noise; 4 Newton iterations keep them within 1e-3 N over 1 s.
    # Newton factorises a dense nv x nv matrix (nv = 574 on the soft floor): 4x the CPU cost.
    # With feedback on, 1 s soft rollouts are batch-sensitive under either solver (up to 6% under
    # CG 8, 69% under Newton 4: float32 round-off grown by the gait's chaos; docs/design.md).
    solver: str = "Newton"
    iterations: int = 4  # solver iterations per physics step (MuJoCo's opt.iterations)
    ls_iterations: int = 6  # line-search steps per iteration (MuJoCo's opt.ls_iterations)
    # dimensionless; rarely met in float32: in motion the iteration cap binds in most steps
    # (docs/design.md, "Timestep, solver, precision")
    tolerance: float = 1e-10
    cone: str = "pyramidal"  # friction cone: MuJoCo's default; the arrow solve needs it
    # How Newton solves for its search direction: "arrow" runs MJX's Newton iterates with the
    # Hessian solved through the Schur complement of the robot's 20 dofs (block dofs and servo
    # references couple to nothing but the robot; solver/newton.py): equal to round-off,
    # 5.4-6.5x faster a soft CPU step. "dense" is MJX's `mjx.step`, its Cholesky of all nv x nv.
    # The hard floor runs the arrow too (its diagonal: the 14 servo references); hard-floor runs
    # saved under schema version 3 or older ran MJX's step and resume with the arrow (the same
    # iterates to round-off, not the same bits). CG and elliptic cones ignore it. Runs saved under
    # schema version 1 used "dense" and keep it when resumed (config/files.py, ADDED_IN).
    newton_hessian: str = "arrow"
    # How the arrow solve's loops are traced (newton.solve): "while" as MJX (a while loop over the
    # Newton iterations, a scan over each line search's zoom steps); "unrolled_linesearch" and
    # "unrolled" trace those loops as straight-line masked copies: the same iterates, a loop-free
    # program for XLA to fuse (faster on the GPU, slower on the CPU, docs/performance.md). "auto"
    # is the backend's fastest (AUTO_SOLVE: unrolled on the GPU, while elsewhere), chosen when a
    # Simulator is built (`resolved`). Runs saved under schema version 2 or older ran "while".
    solver_loop: str = "auto"
    # The arrow solve's line search (newton.solve): "zoom" is MJX's (up to ls_iterations zoom steps
    # in a scan, 75% of the soft step's solver thunks on the CPU); "exact" finds the line's
    # minimum in one sort of the rows' breakpoints, loop-free (solver/linesearch.py);
    # "exact_fused" is that search in one Pallas kernel, a bisection of the derivative in place of
    # the sort (solver/linesearch_kernel.py; off the GPU Pallas's interpreter, slower), the same
    # step to round-off. "auto": exact_fused on the GPU (H100: a soft step at batch 256 in
    # 2.46-2.47 ms against exact's 2.76-2.85, docs/performance.md), zoom elsewhere (AUTO_SOLVE).
    # Runs saved under schema version 2 or older ran "zoom"; GPU runs saved "auto" under 3 to 9
    # ran and resume with "exact" (config/files.py, AUTO_BEFORE).
    line_search: str = "auto"
    # How the arrow solve's 20 x 20 Schur complement (the robot's own dofs) is solved each Newton
    # iteration (newton.arrow_hessian_solve): "cholesky" is jax.scipy's cho_factor and cho_solve
    # (on the GPU a batched library Cholesky and two triangular solves); "fused" is one Pallas
    # kernel doing all three (solver/cholesky_kernel.py; off the GPU Pallas's interpreter,
    # slower). The same factorisation either way, so the same iterates to float round-off. "auto":
    # fused on the GPU (H100: a dt 8 ms soft generation of 256 in 10.1-10.3 s against cholesky's
    # 10.2-10.3, and 9.7 s against 10.4 with XLA's while-loop command buffers,
    # docs/performance.md), cholesky elsewhere (AUTO_SOLVE). Runs saved under schema version 3 or
    # older ran "cholesky".
    schur_solve: str = "auto"
    # MJX's contact cap: a condim group keeps its deepest this many contacts, the ground plane's
    # included (0: every pair's contact, 570 on the soft floor). It drops nothing with force while
    # fewer press at once (physics.sim.pressing_contacts: the step is then the uncapped one but
    # for the contacts' order), and a rollout in which as many press as it keeps is flagged
    # (Score.contact_overflow; scored by `cap_overflow`), never silent. 384: above what the robot
    # presses on the softest floor the sweeps use (371 at E = 1e3 Pa, at rest and in 2 s of
    # sidewinding; at the paper's 8.75e3: 201 at rest, 271 in the first 0.4 s of sidewinding from
    # the straight pose; experiments/results/cap_static.json, tests/test_floor.py); 1,564
    # constraint rows against the uncapped 2,308. The hard floor's 30 contacts never reach it.
    # Runs saved under schema version 7 or older ran uncapped (0) unless they set a cap.
    max_contact_points: int = 384
    # What a rollout in which the cap may have dropped a contact with force scores (the block
    # slots' overflow: floor.slots_overflow): "diverged" counts the pressing contacts each step
    # (Score.contact_overflow) and scores such a run as diverged (f = inf), since its physics is
    # not the floor's; "scored" counts nothing and scores every run as simulated, lost contacts
    # and all: the program and the scores of every run saved under schema version 7 or older (so
    # they resume as they ran).
    cap_overflow: str = "diverged"

    def __post_init__(self):
        if not self.timestep > 0:
            raise ValueError(f"timestep must be positive, got {self.timestep}")
        if self.solver not in ("CG", "Newton"):
            raise ValueError(f"solver must be CG or Newton, got {self.solver!r}")
        if self.cone not in ("pyramidal", "elliptic"):
            raise ValueError(f"cone must be pyramidal or elliptic, got {self.cone!r}")
        if self.newton_hessian not in ("dense", "arrow"):
            raise ValueError(f"newton_hessian must be dense or arrow, got {self.newton_hessian!r}")
        if self.solver_loop not in ("auto",) + SOLVER_LOOPS:
            raise ValueError(f"solver_loop must be auto or one of {SOLVER_LOOPS}, got {self.solver_loop!r}")
        if self.line_search not in ("auto",) + LINE_SEARCHES:
            raise ValueError(f"line_search must be auto or one of {LINE_SEARCHES}, got {self.line_search!r}")
        if self.cap_overflow not in CAP_OVERFLOWS:
            raise ValueError(f"cap_overflow must be one of {CAP_OVERFLOWS}, got {self.cap_overflow!r}")
        if self.max_contact_points < 0:
            raise ValueError(f"max_contact_points must be >= 0 (0: no cap), got {self.max_contact_points}")
        if self.schur_solve not in ("auto",) + SCHUR_SOLVES:
            raise ValueError(f"schur_solve must be auto or one of {SCHUR_SOLVES}, got {self.schur_solve!r}")

    def resolved(self, backend: str) -> "SimConfig":
        """This config with "auto" solver_loop, line_search and schur_solve replaced by what
        `backend` (a JAX backend name: "gpu", "cpu", ...) runs fastest (AUTO_SOLVE; MJX's own
        loops and jax.scipy's Cholesky elsewhere); explicit choices are kept."""
        choice = AUTO_SOLVE.get(backend, MJX_SOLVE)
        return dataclasses.replace(self, **{k: v for k, v in choice.items() if getattr(self, k) == "auto"})

    def uses_arrow(self) -> bool:
        """Whether a step runs newton.py's arrow solve (Newton, pyramidal cones), on either floor."""
        return self.newton_hessian == "arrow" and self.solver == "Newton" and self.cone == "pyramidal"


@dataclasses.dataclass(frozen=True)
class CPGConfig:
    """Internal parameters of every Matsuoka oscillator (Appendix A, Eq. 9).

    The paper's values (its Figure 7, from Tamura et al. 2020) are not public. We choose them from
    Matsuoka's (1985, 1987) conditions for a stable limit cycle of a flexor/extensor pair,
    1 + tau/tau' < w_fe < 1 + beta (here 1.5 < 3 < 7), with tau' = 2 tau (the usual ratio) and:
    - beta = 6, w_fe = 3: strong self-inhibition keeps the excitatory chain of Figure 6 from
      amplifying along the body; with the paper's Table 1 weights (feedback off) the joint
      amplitudes settle between 0.3 and 0.95 rad, inside the +-1.43 rad range (with beta = 2.5,
      w_fe = 2 they grow to 2.7 rad at the tail);
    - tau = 0.19 s: a period of about 1 s, a typical sidewinding frequency for a 1.35 m snake;
    - u0 = 1: the network is positively homogeneous in (u, v, u0) without feedback, so u0 sets
      the amplitude scale, and with it how strong the tactile feedback is relative to the drive.
    tests/test_cpg.py checks the cycle against a float64 integration.
    """

    beta: float = 6.0  # adaptation (self-inhibition) gain
    w_fe: float = 3.0  # mutual inhibition between flexor and extensor
    tau: float = 0.19  # s, membrane time constant
    tau_prime: float = 0.38  # s, adaptation time constant
    u0: float = 1.0  # tonic drive from the upper centre (constant, Sec. 3)
    init_noise: float = 0.01  # std of the seeded perturbation of the initial state (our choice)


@dataclasses.dataclass(frozen=True)
class ObjectiveConfig:
    """The objective f = A / V + B * P (Eqs. 4-8, Sec. 5.1)."""

    A: float = 100.0  # weight of the speed term, Sec. 5.1
    B: float = 1.0  # weight of the power term, Sec. 5.1
    duration: float = 30.0  # s, T in Sec. 5.1
    supply_voltage: float = 12.0  # V, E_v in Eq. 7 (Sec. 4.1.2)
    current_per_torque: float = 0.6548  # A/(N m), lambda in Eq. 8
    # Before t = 0 the robot settles for this long with the CPG held and joints straight, so that
    # the sinkage into a soft floor is not counted as travel (our choice; the paper is silent).
    settle_time: float = 0.25

    def __post_init__(self):
        if not self.duration > 0:
            raise ValueError(f"duration must be positive, got {self.duration}")
        if self.settle_time < 0:
            raise ValueError(f"settle_time must be >= 0, got {self.settle_time}")


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """Everything that fixes the compiled model."""

    robot: RobotConfig = RobotConfig()
    servo: ServoConfig = ServoConfig()
    floor: FloorConfig = FloorConfig()
    sim: SimConfig = SimConfig()


# The optimisers a search can run (optim/strategies.py): the paper's GA, or one of evosax's
# distribution-based strategies (CMA-ES, separable CMA-ES, SNES).
OPTIMIZERS = ("ga", "cma_es", "sep_cma_es", "snes")


@dataclasses.dataclass(frozen=True)
class GAConfig:
    """Optimiser settings: the paper's GA (Sec. 4.2) or an evosax strategy (`optimizer`). The
    paper's GA values (its Figure 10) are not public; these are our choices."""

    # ours: the paper's GA by default; an evosax strategy searches the same genes in their ranges
    optimizer: str = "ga"
    population: int = 64  # a device batch that fills a GPU well and runs on a CPU in minutes
    generations: int = 50  # generations run in total (ask, evaluate, tell)
    truncation_rank: int = 32  # k_t: the better half may become parents
    crossover_rate: float = 0.9  # probability that a child is a uniform crossover (else a copy)
    mutation_rate: float = 1.0 / 120  # per bit: one flipped bit per genome on average
    elite: int = 2  # best individuals copied unchanged (elitism, Sec. 4.2)
    bits: int = 12  # Sec. 4.2
    # The paper's future work (Sec. 6): search Eq. 9's internal parameters too, as 5 more genes
    # (cpg.INTERNAL_NAMES: beta, w_fe, tau, tau', u0) on these ranges. Our choice of ranges: they
    # hold CPGConfig's defaults and span periods of about 0.25-2.5 s and Matsuoka's oscillating
    # region 1 + tau/tau' < w_fe < 1 + beta as well as non-oscillating corners (which score badly).
    internal_genes: bool = False
    internal_low: tuple = (1.0, 1.0, 0.05, 0.1, 0.5)
    internal_high: tuple = (10.0, 5.0, 0.5, 1.0, 2.0)
    # evosax strategies only (their other hyper-parameters are evosax's defaults for the
    # population and the number of genes): the initial step size, in units of each gene's range
    # (evosax's default 1.0: the first population spreads over the whole box)
    std_init: float = 1.0

    def __post_init__(self):
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(f"optimizer must be one of {', '.join(OPTIMIZERS)}, got {self.optimizer!r}")
        if not self.std_init > 0:
            raise ValueError(f"std_init must be positive, got {self.std_init}")
        if self.population < 2:
            raise ValueError(f"population must be at least 2, got {self.population}")
        if self.generations < 1:
            raise ValueError(f"generations must be at least 1, got {self.generations}")
        if not 1 <= self.truncation_rank <= self.population:
            raise ValueError(f"truncation_rank k_t must be in 1..population ({self.population}), "
                             f"got {self.truncation_rank}")
        if not 0 <= self.elite < self.population:
            raise ValueError(f"elite must be in 0..population-1, got {self.elite}")
        for name in ("crossover_rate", "mutation_rate"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if not 1 <= self.bits <= 24:
            raise ValueError(f"bits must be in 1..24, got {self.bits}")
        if len(self.internal_low) != 5 or len(self.internal_high) != 5:
            raise ValueError("internal_low and internal_high need 5 values (beta, w_fe, tau, tau', u0)")
        if not all(lo < hi for lo, hi in zip(self.internal_low, self.internal_high)):
            raise ValueError(f"internal_low must be below internal_high, got {self.internal_low} "
                             f"and {self.internal_high}")
        if min(self.internal_low[2:4]) <= 0:
            raise ValueError(f"the time constants tau, tau' must stay positive, got lows {self.internal_low[2:4]}")


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """How a search runs (not what it searches)."""

    seed: int = 0  # GA and CPG-noise keys derive from it; same seed, same run
    runs: int = 1  # independent GA runs side by side in one batch, seeds seed, seed+1, ...
    feedback: bool = True  # tactile feedback on (Eq. 2); off gives the paper's alpha'/beta'
    checkpoint_every: int = 5  # generations between orbax checkpoints (and one at the end)
    keep_checkpoints: int = 3  # the last k are kept; an unreadable one falls back to the previous
    # Robust objective: score every individual on several floors at once. Young's
    # moduli (Pa, soft floor only) and frictions; an empty list keeps [floor]'s single value,
    # two non-empty lists pair up element by element.
    floor_E: tuple = ()
    floor_friction: tuple = ()
    aggregate: str = "mean"  # f over those floors: "mean" or "max" (the worst case)
    # Draws per individual and generation (ours): each individual is scored from this many
    # perturbed initial CPG states and its f is their mean (inf if any diverged). One draw is
    # the paper's; its best f is then its luckiest draw (the winner's curse, docs/results.md),
    # and k draws cost k times the rollouts.
    evaluations: int = 1
    # Stop early (ours; the paper ran a fixed few generations): once `min_generations` are done,
    # when no run's best f improved in the last `patience` generations (0: run all of
    # `ga.generations`, which stays the most there are).
    patience: int = 0
    min_generations: int = 0

    def __post_init__(self):
        for name in ("floor_E", "floor_friction"):
            values = tuple(float(x) for x in getattr(self, name))
            if any(not x >= 0 for x in values) or (name == "floor_E" and any(x == 0 for x in values)):
                raise ValueError(f"{name} values must be positive, got {values}")
            object.__setattr__(self, name, values)
        if self.floor_E and self.floor_friction and len(self.floor_E) != len(self.floor_friction):
            raise ValueError(f"floor_E and floor_friction must have the same length when both are "
                             f"given, got {len(self.floor_E)} and {len(self.floor_friction)}")
        if self.aggregate not in ("mean", "max"):
            raise ValueError(f"aggregate must be 'mean' or 'max', got {self.aggregate!r}")
        if self.runs < 1:
            raise ValueError(f"runs must be at least 1, got {self.runs}")
        if self.evaluations < 1:
            raise ValueError(f"evaluations must be at least 1, got {self.evaluations}")
        if self.patience < 0 or self.min_generations < 0:
            raise ValueError(f"patience and min_generations must be >= 0, got {self.patience} and "
                             f"{self.min_generations}")
        if self.checkpoint_every < 1:
            raise ValueError(f"checkpoint_every must be at least 1, got {self.checkpoint_every}")
        if self.keep_checkpoints < 1:
            raise ValueError(f"keep_checkpoints must be at least 1, got {self.keep_checkpoints}")


@dataclasses.dataclass(frozen=True)
class SearchConfig:
    """Everything `python -m snake_mjx.search` uses; written to `config.toml` in its output.

    The defaults are a real but small search that finishes on a CPU laptop in minutes: the hard
    floor, 32 individuals, 12 generations, T = 4 s (about 10 minutes on
    a 2-core CPU, seconds on a GPU). The paper's setup (soft floor, T = 30 s) is
    `experiments/configs/paper_soft.toml`; every value can be set from a TOML file or the CLI.
    """

    robot: RobotConfig = RobotConfig()
    servo: ServoConfig = ServoConfig()
    floor: FloorConfig = FloorConfig(kind="hard")
    sim: SimConfig = SimConfig()
    cpg: CPGConfig = CPGConfig()
    objective: ObjectiveConfig = ObjectiveConfig(duration=4.0)
    ga: GAConfig = GAConfig(population=32, generations=12, truncation_rank=16)
    run: RunConfig = RunConfig()

    @property
    def model(self) -> ModelConfig:
        return ModelConfig(robot=self.robot, servo=self.servo, floor=self.floor, sim=self.sim)
