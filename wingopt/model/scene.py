"""The scene: what loads and boundary conditions act on the margin.

A :class:`Scene` is a frozen description in the user's units.  Solvers work on
its nondimensional form, a :class:`NondimensionalScene` (:meth:`Scene.nondimensional`;
its own type, so that the two cannot be swapped where a function takes both): lengths
in units of the margin length L, forces in units of a force scale F0 (the applied
force under load control, the ``force`` argument as a unit under displacement
control), so

    kappa~ = kappa / (F0 L^2),   p~ = p L / F0,   d~ = d / L.

Sign conventions: the chord runs along +x from the anterior hinge r(0) = 0 to
r(L) = (d, 0); a wing margin runs up, over and down (clockwise) above it.
Pressure p > 0 pushes the margin outward and increases the blade area; p < 0
is blade tension.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from wingopt._checks import real
from wingopt.model.stiffness import Stiffness
from wingopt.model.veins import Vein

__all__ = [
    "Scene",
    "NondimensionalScene",
    "BOUNDARY_CONDITIONS",
    "checked_scene",
    "checked_nd",
    "nondimensional_of",
    "as_scene",
]

BOUNDARY_CONDITIONS = ("pinned", "clamped")


@dataclass(frozen=True)
class Scene:
    """Loads and boundary conditions on a margin of stiffness ``stiffness``.

    Parameters
    ----------
    stiffness : Stiffness
        kappa(s) on ``[0, L]``, in force x length^2 (nondimensional when L = F = 1).
    force : float
        Pinching force F (> 0) under load control.  Under displacement control it
        only sets the force unit; the force is then an output.
    chord : float or None
        None for load control; otherwise the prescribed end-to-end distance d
        along the chord (|d| < L): displacement control.  d < 0 crosses the ends: a
        self-crossing loop wing (F > 0), or a margin held in tension (F < 0, often the
        pinched wing turned by 180 degrees), which :func:`wingopt.solve` reports as a
        tensile branch in its ``message``.
    pressure : float
        Homogeneous blade pressure p (force per length); p < 0 is tension.
        The pressure term is only built into the model when p != 0.
    start, end : {"pinned", "clamped"}
        Boundary condition at s = 0 (anterior hinge) and s = L (posterior hinge).
    start_angle, end_angle : float or None
        Tangent angle (radians, from the +x chord direction) at a clamped end.
    length : float or None
        Margin length L; defaults to ``stiffness.length``.
    veins : sequence of Vein
        Cables pulling margin points towards their anchors (:class:`~wingopt.model.veins.Vein`,
        in the scene's units; each junction 0 < s < L).  The vein term is only
        built into the model when a scene has veins.

    Examples
    --------
    >>> import wingopt
    >>> scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.1), force=1.0)
    >>> scene.control, scene.replace(chord=0.3).control
    ('load', 'displacement')

    Pressure p > 0 pushes the margin outward, so the blade area grows with p:

    >>> wing = wingopt.Scene(stiffness=wingopt.profiles.asymmetric_bump(), force=1.0)
    >>> [round(wingopt.solve(wing.replace(pressure=p), tolerance=1e-6).area, 3) for p in (-0.3, 0.0, 0.3)]
    [0.102, 0.113, 0.122]
    """

    stiffness: Stiffness
    force: float = 1.0
    chord: float | None = None
    pressure: float = 0.0
    start: str = "pinned"
    end: str = "pinned"
    start_angle: float | None = None
    end_angle: float | None = None
    length: float | None = None
    veins: tuple = ()

    def __post_init__(self):
        if not isinstance(self.stiffness, Stiffness):
            if callable(self.stiffness):
                raise TypeError(
                    "stiffness must be a wingopt.Stiffness; wrap a callable with "
                    "Stiffness.from_function(f)"
                )
            raise TypeError(
                f"stiffness must be a wingopt.Stiffness, got {type(self.stiffness).__name__}"
            )
        length = self.stiffness.length if self.length is None else real("length", self.length)
        if length <= 0:
            raise ValueError(f"length must be > 0, got {length}")
        object.__setattr__(self, "length", length)
        force = real("force", self.force)
        if force <= 0:
            raise ValueError(
                f"force must be > 0 (a pinching force; the chord direction is fixed), got {force}"
            )
        object.__setattr__(self, "force", force)
        chord = real("chord", self.chord, allow_none=True)
        if chord is not None and abs(chord) >= length:
            raise ValueError(
                f"chord must satisfy |chord| < length = {length} (an inextensible margin), got {chord}"
            )
        object.__setattr__(self, "chord", chord)
        object.__setattr__(self, "pressure", real("pressure", self.pressure))
        for end_name, angle_name in (("start", "start_angle"), ("end", "end_angle")):
            bc = getattr(self, end_name)
            low = bc.lower() if isinstance(bc, str) else None
            if low not in BOUNDARY_CONDITIONS:
                hint = " (did you mean 'clamped'?)" if low in ("fixed", "clamp") else ""
                raise ValueError(
                    f"{end_name} must be one of {BOUNDARY_CONDITIONS}, got {bc!r}{hint}"
                )
            object.__setattr__(self, end_name, low)
            angle = real(angle_name, getattr(self, angle_name), allow_none=True)
            if low == "clamped" and angle is None:
                raise ValueError(
                    f"{angle_name} is required when {end_name}='clamped' (radians from the chord)"
                )
            if low == "pinned" and angle is not None:
                raise ValueError(
                    f"{angle_name} only applies to a clamped {end_name}; got {end_name}='pinned'"
                )
            object.__setattr__(self, angle_name, angle)
        if abs(self.stiffness.length - length) > 1e-12 * length:
            raise ValueError(
                f"length = {length} differs from stiffness.length = {self.stiffness.length}; "
                "use stiffness.with_length(length)"
            )
        object.__setattr__(self, "veins", _checked_veins(self.veins, length))

    # ------------------------------------------------------------------ views
    @property
    def control(self) -> str:
        """``"load"`` (force given) or ``"displacement"`` (chord given)."""
        return "load" if self.chord is None else "displacement"

    @property
    def force_unit(self) -> float:
        """The force scale F0 of :meth:`nondimensional`: the ``force`` field, under either control."""
        return self.force

    @property
    def pinned_pinned(self) -> bool:
        """True when both ends are pinned."""
        return self.start == "pinned" and self.end == "pinned"

    def replace(self, **changes) -> Scene:
        """A new scene with the given fields changed (validated again).

        Examples
        --------
        >>> import wingopt
        >>> scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.1))
        >>> scene.replace(end="clamped", end_angle=-1.0).end
        'clamped'
        >>> scene.replace(chord=1.5)
        Traceback (most recent call last):
        ...
        ValueError: chord must satisfy |chord| < length = 1.0 (an inextensible margin), got 1.5
        """
        return replace(self, **changes)

    def nondimensional(self) -> NondimensionalScene:
        """The scene in units L = 1 and force unit 1 (kappa/(F L^2), p L/F, d/L): what the solvers read.

        A :class:`NondimensionalScene`, its own type, so that it cannot stand in for the
        scene it came from.  Vein junctions and anchors are divided by L, tensions by F.
        A scene already in these units (L = 1, F = 1) keeps its stiffness, loads and veins as
        they are.

        Examples
        --------
        A margin of length 2 pinched by F = 4 with kappa = 0.8: kappa/(F L^2) = 0.05,
        the buckling-load ratio F L^2 / (pi^2 kappa) of the uniform rod is unchanged:

        >>> import numpy as np, wingopt
        >>> scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.8, length=2.0), force=4.0,
        ...                       pressure=0.5)
        >>> nd = scene.nondimensional()
        >>> type(nd).__name__, nd.length, nd.force, round(nd.stiffness(0.5), 6), nd.pressure   # p L / F
        ('NondimensionalScene', 1.0, 1.0, 0.05, 0.25)
        >>> ratio = lambda sc: sc.force * sc.length ** 2 / (np.pi ** 2 * sc.stiffness(0.0))
        >>> round(ratio(scene), 6) == round(ratio(nd), 6)
        True
        >>> scene.replace(chord=1.2).nondimensional().chord                 # d / L
        0.6
        """
        L, F0 = self.length, self.force_unit
        if L == 1.0 and F0 == 1.0 and not self.veins:
            # this scene's fields passed the checks of a Scene of length 1 when it was made: the
            # nondimensional scene takes them as they are (what its own checks would return)
            nd = object.__new__(NondimensionalScene)
            for name in _ND_FIELDS:
                object.__setattr__(nd, name, getattr(self, name))
            return nd
        if L == 1.0 and F0 == 1.0:
            return NondimensionalScene(
                stiffness=self.stiffness,
                force=self.force,
                chord=self.chord,
                pressure=self.pressure,
                start=self.start,
                end=self.end,
                start_angle=self.start_angle,
                end_angle=self.end_angle,
                veins=self.veins,
            )
        k = self.stiffness
        unit = Stiffness(
            lambda sig: np.asarray(k(np.asarray(sig, dtype=float) * L)) / (F0 * L * L),
            1.0,
            k.unit_breakpoints,
            k.name,
            dict(k.description, nondimensionalised=True),
        )
        return NondimensionalScene(
            stiffness=unit,
            force=1.0,
            chord=None if self.chord is None else self.chord / L,
            pressure=self.pressure * L / F0,
            start=self.start,
            end=self.end,
            start_angle=self.start_angle,
            end_angle=self.end_angle,
            veins=tuple(v.scaled(L, F0) for v in self.veins),
        )

    def describe(self) -> dict:
        """JSON-friendly summary."""
        return {
            "stiffness": self.stiffness.name,
            "stiffness_description": self.stiffness.description,
            "length": self.length,
            "force": self.force,
            "chord": self.chord,
            "pressure": self.pressure,
            "control": self.control,
            "start": self.start,
            "end": self.end,
            "start_angle": self.start_angle,
            "end_angle": self.end_angle,
            "veins": [v.describe() for v in self.veins],
        }


@dataclass(frozen=True)
class NondimensionalScene:
    """A scene in the solvers' units: L = 1 and force unit F0 = 1 (:meth:`Scene.nondimensional`).

    kappa means kappa / (F0 L^2), p means p L / F0, the chord d / L; vein junctions and
    anchors are in units of L, tensions in units of F0.  ``force`` is F / F0: 1 for the scene
    itself, other values along a force sweep (:meth:`replace`).  It holds what the solvers
    read and is its own type, not a :class:`Scene`: a function taking both a scene and its
    nondimensional form (``scene, nd``) refuses the two swapped with a TypeError, and a
    dimensional scene passed as ``nd`` is refused too.  The fields are validated as a
    :class:`Scene` of length 1 would be.  Frozen, hashable and compared by value, like
    :class:`Scene`.

    Examples
    --------
    >>> import wingopt
    >>> scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.4, length=2.0), force=2.0)
    >>> nd = scene.nondimensional()
    >>> nd
    NondimensionalScene(uniform, F=1, load, pinned-pinned)
    >>> nd.length, nd.force_unit, nd.replace(force=1.5).force
    (1.0, 1.0, 1.5)
    >>> nd == scene.nondimensional(), wingopt.Scene(stiffness=nd.stiffness).nondimensional() == nd
    (False, True)
    """

    stiffness: Stiffness
    force: float = 1.0
    chord: float | None = None
    pressure: float = 0.0
    start: str = "pinned"
    end: str = "pinned"
    start_angle: float | None = None
    end_angle: float | None = None
    veins: tuple = ()

    def __post_init__(self):
        unit = self.unit_scene()  # the checks of a Scene of length 1
        for name in _ND_FIELDS[1:]:  # all but the stiffness
            object.__setattr__(self, name, getattr(unit, name))

    def __repr__(self) -> str:
        loads = [f"F={self.force:g}" if self.chord is None else f"d={self.chord:g}"]
        if self.pressure:
            loads.append(f"p={self.pressure:g}")
        if self.veins:
            loads.append(f"{len(self.veins)} veins")
        return (
            f"NondimensionalScene({self.stiffness.name}, {', '.join(loads)}, {self.control}, "
            f"{self.start}-{self.end})"
        )

    @property
    def length(self) -> float:
        """The margin length: 1."""
        return 1.0

    @property
    def force_unit(self) -> float:
        """The force unit: 1."""
        return 1.0

    @property
    def control(self) -> str:
        """``"load"`` (force given) or ``"displacement"`` (chord given)."""
        return "load" if self.chord is None else "displacement"

    @property
    def pinned_pinned(self) -> bool:
        """True when both ends are pinned."""
        return self.start == "pinned" and self.end == "pinned"

    def replace(self, **changes) -> NondimensionalScene:
        """A new nondimensional scene with the given fields changed (validated again).

        Examples
        --------
        >>> import wingopt
        >>> nd = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.1)).nondimensional()
        >>> nd.replace(chord=0.4).control
        'displacement'
        """
        return replace(self, **changes)

    def nondimensional(self) -> NondimensionalScene:
        """Itself: already in units L = 1, F0 = 1 (as :meth:`Scene.nondimensional` of :meth:`unit_scene`).

        Examples
        --------
        >>> import wingopt
        >>> nd = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.1), force=2.0).nondimensional()
        >>> nd.nondimensional() is nd
        True
        """
        return self

    def unit_scene(self) -> Scene:
        """The :class:`Scene` of length 1 and force unit 1 with these fields (a user's scene again).

        Its :meth:`Scene.nondimensional` is this scene: solving it gives the nondimensional
        shape.

        Examples
        --------
        >>> import wingopt
        >>> nd = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.4, length=2.0), force=2.0).nondimensional()
        >>> unit = nd.unit_scene()
        >>> type(unit).__name__, unit.length, unit.nondimensional() == nd
        ('Scene', 1.0, True)
        """
        return Scene(
            stiffness=self.stiffness,
            force=self.force,
            chord=self.chord,
            pressure=self.pressure,
            start=self.start,
            end=self.end,
            start_angle=self.start_angle,
            end_angle=self.end_angle,
            length=1.0,
            veins=self.veins,
        )

    def describe(self) -> dict:
        """JSON-friendly summary (the :meth:`Scene.describe` of :meth:`unit_scene`, marked nondimensional)."""
        return dict(self.unit_scene().describe(), nondimensional=True)


#: the fields of a NondimensionalScene (all of them a Scene's too)
_ND_FIELDS = (
    "stiffness",
    "force",
    "chord",
    "pressure",
    "start",
    "end",
    "start_angle",
    "end_angle",
    "veins",
)


def checked_scene(name: str, value) -> Scene:
    """``value`` if it is a dimensional :class:`Scene`, else TypeError naming ``name``.

    A :class:`NondimensionalScene` is refused with its own message: where a function takes both
    ``scene`` and ``nd``, the scene's units (L, F0) turn the nondimensional solution back into the
    user's, and the nondimensional scene in their place would silently drop them.

    Examples
    --------
    >>> import wingopt
    >>> scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.1))
    >>> checked_scene("scene", scene) is scene
    True
    >>> checked_scene("scene", scene.nondimensional())
    Traceback (most recent call last):
    ...
    TypeError: scene must be a wingopt.Scene in the user's units, got a NondimensionalScene (is it swapped with nd?)
    """
    if isinstance(value, Scene):
        return value
    if isinstance(value, NondimensionalScene):
        raise TypeError(
            f"{name} must be a wingopt.Scene in the user's units, got a NondimensionalScene "
            "(is it swapped with nd?)"
        )
    raise TypeError(f"{name} must be a wingopt.Scene, got {type(value).__name__}")


def checked_nd(name: str, value) -> NondimensionalScene:
    """``value`` if it is a :class:`NondimensionalScene`, else TypeError naming ``name``.

    Examples
    --------
    >>> import wingopt
    >>> scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.1))
    >>> checked_nd("nd", scene)
    Traceback (most recent call last):
    ...
    TypeError: nd must be a NondimensionalScene (scene.nondimensional()), got a Scene (is it swapped with scene?)
    """
    if isinstance(value, NondimensionalScene):
        return value
    hint = " (is it swapped with scene?)" if isinstance(value, Scene) else ""
    article = "a " if isinstance(value, Scene) else ""
    raise TypeError(
        f"{name} must be a NondimensionalScene (scene.nondimensional()), "
        f"got {article}{type(value).__name__}{hint}"
    )


def nondimensional_of(scene, nd=None) -> NondimensionalScene:
    """``nd`` for the dimensional ``scene``: ``scene.nondimensional()`` when ``nd`` is None.

    The check of a function taking both: ``scene`` must be a :class:`Scene` and ``nd`` a
    :class:`NondimensionalScene` (TypeError naming the argument otherwise, the two swapped
    included).

    Examples
    --------
    >>> import wingopt
    >>> scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.4, length=2.0), force=2.0)
    >>> nd = nondimensional_of(scene)
    >>> nondimensional_of(scene, nd) is nd
    True
    >>> nondimensional_of(nd, scene)
    Traceback (most recent call last):
    ...
    TypeError: scene must be a wingopt.Scene in the user's units, got a NondimensionalScene (is it swapped with nd?)
    """
    checked_scene("scene", scene)
    return scene.nondimensional() if nd is None else checked_nd("nd", nd)


def as_scene(name: str, value) -> Scene:
    """A public entry point's scene: a :class:`Scene` as it is, a :class:`NondimensionalScene` as its
    :meth:`~NondimensionalScene.unit_scene` (solved in units L = 1, F0 = 1), else TypeError naming ``name``.

    Examples
    --------
    >>> import wingopt
    >>> nd = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.4, length=2.0), force=2.0).nondimensional()
    >>> as_scene("scene", nd).length
    1.0
    >>> as_scene("scene", 0.1)
    Traceback (most recent call last):
    ...
    TypeError: scene must be a wingopt.Scene, got float
    """
    if isinstance(value, Scene):
        return value
    if isinstance(value, NondimensionalScene):
        return value.unit_scene()
    raise TypeError(f"{name} must be a wingopt.Scene, got {type(value).__name__}")


def _checked_veins(veins, length: float) -> tuple:
    """The veins as a tuple of :class:`Vein`, each junction inside the margin (TypeError / ValueError)."""
    if type(veins) is tuple and not veins:  # none (the default)
        return veins
    if isinstance(veins, Vein):
        return (veins,)
    if isinstance(veins, (str, bytes, dict)) or not hasattr(veins, "__iter__"):
        raise TypeError(f"veins must be a sequence of wingopt.Vein, got {type(veins).__name__}")
    out = tuple(veins)
    for i, v in enumerate(out):
        if not isinstance(v, Vein):
            raise TypeError(f"veins[{i}] must be a wingopt.Vein, got {type(v).__name__}")
        if not v.s < length:
            raise ValueError(
                f"veins[{i}].s must satisfy 0 < s < length = {length} (a junction on the margin), "
                f"got {v.s}"
            )
    return out
