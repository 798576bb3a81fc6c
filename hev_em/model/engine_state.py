"""The engine's real state and the rules its starts obey (docs/engine_starts.md).

An engine start costs fuel (engine.start_fuel_g) and the engine keeps a minimum run
(engine.min_on_s) and stop (engine.min_off_s). The state that carries these rules from step
to step is whether the engine runs and for how long it has been in that state: plant state,
so the plant owns it, enforces the rules, and hands it to the law (and to em_node in
StorageState); the DP carries it as a DP state. With all three costs 0 every switch is
allowed and free, the paper's idealisation (hev_em.model.paper).
"""

from __future__ import annotations

from dataclasses import dataclass

from hev_em.model.params import EngineParams

#: A time in state this close below a minimum counts as reaching it (rounding of sums of dt).
TIME_TOL_S = 1e-9


@dataclass(slots=True)
class EngineState:
    """Whether the engine runs, and for how long it has run (or stood) so far, s. A record,
    not changed once built (advance returns a new one); not frozen: built every tick."""

    on: bool
    for_s: float


@dataclass(frozen=True, slots=True)
class StartRules:
    """What a start costs and how long a run and a stop last at least."""

    start_fuel_g: float = 0.0
    min_on_s: float = 0.0
    min_off_s: float = 0.0

    @classmethod
    def of(cls, engine: EngineParams) -> StartRules:
        return cls(engine.start_fuel_g, engine.min_on_s, engine.min_off_s)

    @property
    def free(self) -> bool:
        """True when starts cost nothing and no minimum time applies (the paper's case)."""
        return self.start_fuel_g == 0.0 and self.min_on_s == 0.0 and self.min_off_s == 0.0

    def initial(self) -> EngineState:
        """Before the first step the engine is off, and has been off long enough to start."""
        return EngineState(False, self.min_off_s)

    def may_stop(self, s: EngineState) -> bool:
        """A running engine may stop once it has run min_on_s."""
        return s.for_s >= self.min_on_s - TIME_TOL_S

    def may_start(self, s: EngineState) -> bool:
        """A stopped engine may start once it has stood min_off_s."""
        return s.for_s >= self.min_off_s - TIME_TOL_S

    def allowed(self, s: EngineState, engine_on: bool) -> bool:
        """May the engine be in state `engine_on` during the next step?"""
        if engine_on == s.on:
            return True
        return self.may_stop(s) if s.on else self.may_start(s)

    def start_fuel_of(self, s: EngineState, engine_on: bool) -> float:
        """Fuel a step's switch costs: start_fuel_g when it starts the engine, else 0."""
        return self.start_fuel_g if engine_on and not s.on else 0.0

    @staticmethod
    def advance(s: EngineState, engine_on: bool, dt_s: float) -> EngineState:
        """The state after a step of dt_s with the engine in state `engine_on`."""
        return EngineState(engine_on, s.for_s + dt_s if engine_on == s.on else dt_s)
