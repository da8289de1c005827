"""Argument checks shared by fmeanet.env's ParallelEnv and VectorEnv: one wording for both."""
import warnings
from collections.abc import Mapping

import numpy as np

RENDER_MODES = ("rgb_array", "ansi", "human")
COST_RETURNS = ("infos", "tuple")
RESET_OPTIONS = ("map_index",)


def check_render_mode(render_mode, modes=RENDER_MODES):
    if render_mode is not None and render_mode not in modes:
        raise ValueError(f"render_mode = {render_mode!r}, expected None or one of "
                         + ", ".join(repr(m) for m in modes))


def check_costs(costs):
    if costs not in COST_RETURNS:
        raise ValueError(f"costs = {costs!r}, expected 'infos' (infos[...]['cost'], the default) "
                         "or 'tuple' (safety-gymnasium's 6-tuple step)")


def known_reset_options(options, warned, known=RESET_OPTIONS):
    """The options in `known` that reset() was given, as a dict; a value that is not a dict is
    refused, a key not in `known` is ignored with a UserWarning the first time `warned` (a set)
    lacks it."""
    if options is not None and not isinstance(options, Mapping):
        example = f"{{{known[0]!r}: 0}}" if known else "{}"
        raise ValueError(f"options = {options!r} ({type(options).__name__}), expected a dict "
                         f"such as {example} or None")
    given = {}
    for key, value in (options or {}).items():
        if key in known:
            given[key] = value
        elif key not in warned:
            warned.add(key)
            knows = f"it knows {', '.join(known)}" if known else "it takes none"
            warnings.warn(f"reset options: ignoring {key!r}, which fmeanet.env does not know "
                          f"({knows})", UserWarning, stacklevel=3)
    return given


def seed_value(seed):
    """`seed` as an int if it is an integer 0..2**64-1 (the World's seed), else ValueError:
    int(1.7) would silently play the episode of seed 1."""
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) \
            or not 0 <= int(seed) < 2**64:
        raise ValueError(f"seed = {seed!r} ({type(seed).__name__}), expected an integer "
                         "0..2**64-1 or None")
    return int(seed)
