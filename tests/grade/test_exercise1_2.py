"""Exercise 1.2 through the grader: structural checks on the solution and on wrong answers. (The real training
criterion on the reference solution and the template at zero: exercises/test_exercises.py, run with the
notebooks.)"""
import os

from grade_test_helpers import REPO_ROOT, by_name, edited_source

from spinup_lite.grade import grade_file

SOLUTION = os.path.join(REPO_ROOT, "solutions/problem_set_1/exercise1_2.py")


def solution_with(old, new):
    return edited_source(SOLUTION, old, new)


def test_reference_solution_passes_every_structural_check():
    report = grade_file(SOLUTION, seed=0, skip_training=True)
    assert report.score == report.max_score == 8, report.text()
    assert report.skipped_points == 5 and not report.full_marks     # the training check is not counted


def test_log_std_as_a_plain_tensor_is_caught(submit_checks):
    report = submit_checks("1.2", solution_with("self.log_std = nn.Parameter(torch.full((act_dim,), -0.5))",
                                         "self.log_std = torch.full((act_dim,), -0.5)"),
                    skip_training=True)
    results = by_name(report)
    assert "must be an nn.Parameter" in results["pi.log_std is a trainable parameter of shape [act_dim]"].message
    log_prob = results["pi(obs, act): diagonal Gaussian log-probabilities of shape [batch]"]
    assert not log_prob.passed and "no gradient of the log-probabilities reached log_std" in log_prob.message
    assert results["step(obs) and act(obs, deterministic=True)"].passed


def test_log_prob_not_summed_over_actions_is_caught(submit_checks):
    report = submit_checks("1.2", solution_with("return pi.log_prob(act).sum(dim=-1)", "return pi.log_prob(act)"),
                    skip_training=True)
    message = by_name(report)["pi(obs, act): diagonal Gaussian log-probabilities of shape [batch]"].message
    assert "expected shape [16], got shape [16, 3]" in message and "Sum the log-probabilities" in message
    # With a single action dimension the values agree, but the shape [batch, 1] is still wrong.
    single = by_name(report)["single-dimension action (act_dim 1, like InvertedPendulum)"].message
    assert "expected shape [12], got shape [12, 1]" in single


def test_state_dependent_std_is_caught(submit_checks):
    report = submit_checks("1.2", solution_with("return Normal(self.mu_net(obs), torch.exp(self.log_std))",
                                         "mu = self.mu_net(obs)\n"
                                         "        return Normal(mu, torch.exp(self.log_std) * (1 + mu.abs()))"),
                    skip_training=True)
    assert not by_name(report)["pi(obs, act): diagonal Gaussian log-probabilities of shape [batch]"].passed
    assert "pi.stddev (should be exp(log_std))" in report.text()
