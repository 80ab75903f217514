"""The linear-quadratic check: learned gains and critics against control.dlqr (discounted).

On the 2-state plant with a quadratic critic and a linear actor, the exact answer is in the
family. The references: ``control.dlqr`` on the discounted plant (the optimal gain and the Riccati
value) and the Lyapunov equation of each run's own learned gain (the value of the policy the
critic should be evaluating). Sign or transpose errors in an update move the numbers far away
(an actor stepping the wrong way destabilises the plant; a transposed critic gradient fits
another matrix).
"""

from __future__ import annotations

import numpy as np
import pytest

from toolbox.experiments.adp_lq import lq_check

# measured after 300 episodes (seed 0, 2 runs), `python -c "from toolbox.experiments.adp_lq
# import lq_check; print(lq_check('nshdp', runs=2))"`: value error vs Riccati / vs own policy,
# gain error (from 1.0 at the start u = 0)
#   adhdp       0.050 / 0.107, 0.47
#   nshdp       0.048 / 0.082, 0.39
#   hdp-lambda  0.206 / 0.137, 0.50
#   hdp         0.067 / 0.070, 0.11   (critic with affine terms; constant error 0.044)
#   grhdp       0.063 / 0.066, 0.21   (He et al.'s s(t); GoalCritic J = q(x, u) + h s)
# GrHDP is not robust on this plant: with seed 1 one of the 2 runs diverges, with seed 2 (and
# lr_goal 0.003) it converges (0.097 / 0.099, 0.14) but seed 1 diverges again. Goal and critic
# weights grow together (the reinforcement reaches J only through the product h G) until the actor
# explodes. The seed-0 case is the standard seed of this file, not a chosen one.
BOUNDS = {"adhdp": (0.15, 0.2, 0.7), "nshdp": (0.15, 0.2, 0.7), "hdp-lambda": (0.35, 0.25, 0.7),
          "hdp": (0.15, 0.15, 0.3), "grhdp": (0.15, 0.15, 0.5)}


@pytest.mark.parametrize("algo", sorted(BOUNDS))
def test_critic_reaches_the_riccati_value_and_the_gain_moves_toward_lqr(algo):
    out = lq_check(algo, episodes=300, runs=2, seed=0)
    # reference: control.dlqr on (sqrt(0.95) A, sqrt(0.95) B), Q = I, R = 1
    assert np.allclose(out["K_lqr"], [[0.6632, 0.6695]], atol=1e-3)
    assert out["diverged"] == 0
    value_bound, own_bound, gain_bound = BOUNDS[algo]
    assert out["value_error"] < value_bound
    assert out["own_value_error"] < own_bound
    assert out["gain_error"] < gain_bound
    assert np.all(out["K"] > 0)  # the sign of every gain entry is the LQR sign
    # the learned gain is a stabilising policy whose exact value is above the optimum
    assert np.all(np.linalg.eigvalsh(out["P_own"] - out["P_lqr"]) > -1e-9)
    if algo == "hdp":
        # HDP's V(x) evaluates the behaviour policy, exploration N(0, 0.5^2) included: its
        # constant is s^2 (tr R + gamma tr B'P_K B) / (1 - gamma) (about 7.8 here)
        assert out["c_own"].min() > 7.0
        assert out["constant_error"] < 0.15


def test_learning_curves_leave_the_training_unchanged_and_end_at_the_final_errors(tmp_path):
    from toolbox.experiments.adp_lq import plot_lq_check

    plain = lq_check("nshdp", episodes=30, runs=2, seed=0)
    traced = lq_check("nshdp", episodes=30, runs=2, seed=0, every=10)
    # recording reads the weights only: the same training, to the bit
    assert np.array_equal(plain["K"], traced["K"]) and np.array_equal(plain["P"], traced["P"])
    h = traced["history"]
    assert h["episode"].tolist() == [0, 10, 20, 30]
    # the start u = 0 (a zero linear actor) is gain error 1 exactly
    assert np.allclose(h["gain_error"][0], 1.0)
    # the last record is the final measure, computed at a different place
    assert h["gain_error"][-1].max() == pytest.approx(traced["gain_error"], rel=1e-12)
    assert h["value_error"][-1].max() == pytest.approx(traced["value_error"], rel=1e-12)
    assert plot_lq_check([traced], tmp_path / "lq.png").stat().st_size > 0


def test_bad_recording_period_is_refused():
    with pytest.raises(ValueError, match="every=0 is not allowed"):
        lq_check("adhdp", episodes=2, runs=1, every=0)
