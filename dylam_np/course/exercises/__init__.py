"""Checkers for the notebooks' build-it-yourself exercises: yours against the project's code.

Each ``check_*`` takes the function (or, for DyLam, the class) a student wrote, runs it and
the reference implementation on the same seeded random inputs, a few shapes among them the
edge cases (one row, one component, a saturated tanh, logits of 1000, an episode that ends
mid-rollout), and returns ``"check_gae: passed on 7 random cases"``. On the first problem it
raises ``ExerciseError`` (an ``AssertionError``) whose one line names the case and what is
wrong: the type or shape (got vs expected), the first entry that differs (its index,
expected, got, abs and rel error, and how many entries differ), an input the function
changed, or the exception it raised (how: ``checking.py``); and when the answer makes one of
the exercise's classic slips (the literal Eq. 4.5, the printed ``- eps``, a sign flip, the clip
mask of PPO's surrogate, ddof, a queue without a copy, Eq. 4.6 without its clip), which slip it
is and where it is explained. In a notebook::

    from dylam_np.course.exercises import attempt, check_gae
    attempt(check_gae, my_gae)

One module per chapter (``ch1.py`` ... ``ch7.py``; Chapter 4's DDPG losses in ``ch4_ddpg.py``,
the known slips of its DyLam exercises in ``ch4_slips.py``; the capstone, one DyLam-PPO
iteration, one PPO minibatch update, and the update epochs with the learning-rate schedule, each
checked bit for bit, in ``capstone.py``, ``capstone_update.py`` and ``capstone_learn.py``).
Each docstring says what the student writes. Plainly written solutions are in
``course/solutions/``; ``REFERENCES`` maps each checker to the library code, wrapped to the
student's signature, that it compares with.
"""
import re as _re

from . import capstone, capstone_learn, capstone_update, ch1, ch2, ch3, ch4, ch4_ddpg, ch4_slips, ch5, ch6, ch7
from .checking import REFERENCES, ExerciseError  # noqa: F401
from .capstone import check_dylam_ppo_iteration  # noqa: F401
from .capstone_update import check_ppo_update  # noqa: F401
from .capstone_learn import check_lr_annealing, check_ppo_learn  # noqa: F401
from .ch1 import (check_first_both_mastered, check_simplex_grid,  # noqa: F401
                  check_skill_gradient_norms, check_zeta_history)
from .ch2 import (check_categorical_log_prob_grad, check_clipped_surrogate, check_gae,  # noqa: F401
                  check_linear_backward, check_q_decomposition, check_tanh_backward)
from .ch3 import check_greedy_path, check_potential_shaping  # noqa: F401
from .ch4 import (check_component_advantage, check_dylam_floor, check_dylam_in_the_loop,  # noqa: F401
                  check_dylam_update, check_dynamic_weights, check_inverse_score,
                  check_smooth_returns, check_weighted_advantage)
from .ch4_ddpg import check_actor_loss_and_grad, check_critic_loss_and_grad  # noqa: F401
from .ch5 import (check_first_reach, check_lunar_rewards, check_rescaled_tau,  # noqa: F401
                  check_weight_shift)
from .ch6 import check_ranges_from_data  # noqa: F401
from .ch7 import (check_dwa_weights, check_iqm, check_iqm_bootstrap_ci,  # noqa: F401
                  check_lagrangian_update, check_probability_of_improvement)

CHECKS = {name: globals()[name] for name in REFERENCES}


def solution_source(check, renames=()):
    """The written-out solution of ``check`` (``course.solutions.source``) with each name of
    ``renames`` (``{"gae": "my_gae", ...}``) replaced as a whole word: the notebooks' stubs
    are named ``my_*``, so a solution pasted into its stub's cell shadows no library
    function, and a solution that calls another (``MyDyLam`` calls Eqs. 4.5-4.7) calls the
    student's."""
    from ..solutions import source
    text = source(check)
    for old, new in dict(renames).items():
        text = _re.sub(rf"\b{_re.escape(old)}\b", new, text)
    return text


def attempt(check, fn):
    """What an exercise cell prints: ``check(fn)``'s verdict in one line, without stopping
    the notebook. A stub that still raises ``NotImplementedError`` is "not written yet"; a
    wrong answer prints the checker's diagnosis. Returns True only when ``fn`` passes."""
    name = check.__name__
    try:
        verdict = check(fn)
    except ExerciseError as e:
        if "NotImplementedError" in str(e):
            print(f"{name}: not written yet (replace `raise NotImplementedError` with your code "
                  "and run the cell again)")
        else:
            print(f"{name}: {e}")
        return False
    print(verdict)
    return True
