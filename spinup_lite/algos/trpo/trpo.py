"""Trust Region Policy Optimization (TRPO) and Natural Policy Gradient (NPG), in PyTorch.

Each epoch: collect a batch with the current policy, then take one policy step that approximately
maximizes the surrogate advantage subject to a limit ``delta`` on the mean KL divergence from the old
policy:

1. ``g``: gradient of the surrogate loss at the old parameters (the policy gradient, up to its sign);
2. ``x ~ H^-1 g`` by conjugate gradient, where ``H`` is the Hessian of the mean KL (the Fisher matrix),
   used only through products ``H v`` obtained by differentiating the KL twice;
3. the full step ``sqrt(2 delta / x^T H x) * x`` is what NPG takes. TRPO shrinks it by
   ``backtrack_coeff`` until the step really keeps the KL under ``delta`` and improves the surrogate.

Then the value function is fitted to the rewards-to-go, as in VPG and PPO.
"""
import torch
from torch.distributions import kl_divergence
from torch.optim import Adam

from spinup_lite.algos import on_policy
from spinup_lite.algos.trpo import core
from spinup_lite.utils import checks, parallel
from spinup_lite.utils.logx import EpochLogger

EPS = 1e-8


def conjugate_gradient(matrix_vector_product, b, iters, residual_tol=1e-10):
    """Approximately solve ``A x = b`` for a symmetric positive-definite ``A`` known only through ``A v``.

    Args:
        matrix_vector_product (callable): ``v -> A v`` for a 1-D tensor ``v`` of ``b``'s shape.
        b (torch.Tensor): right-hand side, shape ``[n]``.
        iters (int): at most this many iterations (exact after ``n`` in exact arithmetic).
        residual_tol (float): stop early once the squared residual ``|b - A x|^2`` is below this.

    Returns:
        torch.Tensor ``[n]``: the approximate solution ``x``.
    """
    x = torch.zeros_like(b)
    residual = b.clone()        # b - A x, with x = 0
    direction = b.clone()       # the next search direction, A-conjugate to the previous ones
    residual_sq = residual @ residual
    for _ in range(iters):
        if residual_sq < residual_tol:
            break
        a_direction = matrix_vector_product(direction)
        step = residual_sq / (direction @ a_direction + EPS)
        x += step * direction
        residual -= step * a_direction
        new_residual_sq = residual @ residual
        direction = residual + (new_residual_sq / residual_sq) * direction
        residual_sq = new_residual_sq
    return x


def flat_grad(output, params, **kwargs):
    """Gradient of the scalar ``output`` with respect to ``params``, as one flat vector ``[n_params]``."""
    grads = torch.autograd.grad(output, params, **kwargs)
    return torch.cat([g.reshape(-1) for g in grads])


def set_flat_params(params, flat):
    """Copy the flat vector ``flat`` ``[n_params]`` into the parameter tensors ``params``, in order."""
    offset = 0
    with torch.no_grad():
        for p in params:
            p.copy_(flat[offset:offset + p.numel()].view_as(p))
            offset += p.numel()


def avg_tensor(t):
    """Average a float32 tensor over all processes (identity with one process)."""
    if parallel.num_procs() == 1:
        return t
    return torch.as_tensor(parallel.avg(t.detach().numpy()), dtype=t.dtype)


def trpo(env_fn, actor_critic=core.MLPActorCritic, ac_kwargs=dict(), seed=0, steps_per_epoch=4000,
         epochs=50, gamma=0.99, delta=0.01, vf_lr=1e-3, train_v_iters=80, damping_coeff=0.1, cg_iters=10,
         backtrack_iters=10, backtrack_coeff=0.8, lam=0.97, max_ep_len=1000, logger_kwargs=dict(),
         save_freq=10, algo="trpo", num_envs=1):
    """Trust Region Policy Optimization (with GAE-lambda advantages), or Natural Policy Gradient.

    Args:
        env_fn (callable): takes no arguments and returns a new Gymnasium environment, e.g.
            ``lambda: gymnasium.make("CartPole-v1")``.
        actor_critic (type): the class of the actor-critic, built as
            ``actor_critic(env.observation_space, env.action_space, **ac_kwargs)``: an ``nn.Module`` with
            ``act(obs [obs_dim]) -> action`` (numpy, sampled; ``deterministic=True`` gives the mode),
            ``pi(obs [B, obs_dim], act [B, ...]) -> (distribution, logp_a [B])``, ``pi._distribution(obs)``
            returning a torch distribution for which ``torch.distributions.kl_divergence`` is defined
            (one value per state, ``[B]``), and ``v(obs [B, obs_dim]) -> values [B]``. See
            :class:`spinup_lite.algos.vpg.core.MLPActorCritic`.
        ac_kwargs (dict): extra keyword arguments for ``actor_critic``.
        seed (int): seed for torch, numpy and the environment (process ``i`` uses ``seed + 10000 * i``).
        steps_per_epoch (int): environment steps (state-action pairs) per epoch, summed over processes.
        epochs (int): number of epochs, i.e. of policy updates.
        gamma (float): discount factor, between 0 and 1.
        delta (float): the KL-divergence limit of one TRPO / NPG update (small: 0.01 to 0.05).
        vf_lr (float): learning rate of the value function's Adam optimizer.
        train_v_iters (int): gradient steps on the value function per epoch.
        damping_coeff (float): the damping coefficient β in ``H v -> (H + β I) v``; keeps the conjugate
            gradient stable when ``H`` is nearly singular. Rarely worth changing.
        cg_iters (int): conjugate-gradient iterations; more gives a more accurate ``H^-1 g`` and a slower
            update.
        backtrack_iters (int): most step sizes the TRPO line search tries.
        backtrack_coeff (float): factor (between 0 and 1) by which the line search shrinks the step.
        lam (float): GAE lambda, between 0 and 1 (close to 1).
        max_ep_len (int): longest trajectory, in steps; longer episodes are cut and bootstrapped.
        logger_kwargs (dict): keyword arguments for :class:`~spinup_lite.utils.logx.EpochLogger`
            (``output_dir``, ``exp_name``, ``resume``).
        save_freq (int): save the model every ``save_freq`` epochs (and after the last one). A resume
            checkpoint is written after every epoch regardless.
        algo (str): ``'trpo'`` (with the backtracking line search) or ``'npg'`` (always the full step).
        num_envs (int): environments each process steps side by side, the policy evaluated once per step
            for all of them; ``steps_per_epoch`` stays the epoch's total (each process's share must be
            divisible by ``num_envs``). Each environment's trajectories get their own advantages and
            bootstrap values. 1 (the default) is Spinning Up's single stream.

    Returns:
        The trained actor-critic (``nn.Module``).

    Logged per epoch: Epoch, EpRet (average, std, max, min), EpLen, VVals (average, std, max, min),
    TotalEnvInteracts, LossPi, LossV, DeltaLossPi, DeltaLossV, Entropy, KL (exact mean KL of the step
    taken), BacktrackIters (TRPO only: the index of the accepted step size, ``backtrack_iters`` when none
    was accepted and the policy was left unchanged), Time (seconds).
    """
    checks.check_arguments(trpo, locals())  # bad values fail here, before anything is made

    # Join the process group (if any) first: everything below may talk to the other processes.
    parallel.setup_pytorch_for_parallel()

    logger = EpochLogger(**logger_kwargs)
    logger.save_config(locals())

    envs = on_policy.make_envs(env_fn, num_envs)
    env = envs[0]  # all alike: the first stands for them wherever spaces or a description are needed
    seed = on_policy.seed_everything(seed, envs)

    # Build the actor-critic and give every process rank 0's initial weights.
    ac = actor_critic(env.observation_space, env.action_space, **ac_kwargs)
    parallel.sync_params(ac)
    n_params = [sum(p.numel() for p in module.parameters()) for module in (ac.pi, ac.v)]
    logger.log("Number of parameters: pi: %d, v: %d" % tuple(n_params))

    local_steps = on_policy.local_steps_per_epoch(steps_per_epoch, num_envs)
    buf = on_policy.make_buffer(env, local_steps, gamma, lam, num_envs)

    def compute_loss_pi(data):
        """Minus the surrogate advantage ``mean(pi(a|s) / pi_old(a|s) * A)`` (a scalar tensor)."""
        _, logp = ac.pi(data["obs"], data["act"])
        return -(torch.exp(logp - data["logp"]) * data["adv"]).mean()

    def compute_kl(data, pi_old):
        """Mean over the batch of KL(pi_old(.|s) || pi(.|s)) (a scalar tensor)."""
        return kl_divergence(pi_old, ac.pi._distribution(data["obs"])).mean()

    # TRPO's policy step needs no optimizer; only the value function is trained by gradient descent.
    vf_optimizer = Adam(ac.v.parameters(), lr=vf_lr)

    logger.setup_pytorch_saver(ac, env.observation_space, env.action_space, ac_kwargs)

    def update():
        data = buf.get()
        pi_params = list(ac.pi.parameters())
        with torch.no_grad():
            pi_old = ac.pi._distribution(data["obs"])  # fixed: built from tensors that carry no graph
            entropy = pi_old.entropy().mean().item()

        # 1. The gradient g of the surrogate loss, averaged over processes.
        loss_pi = compute_loss_pi(data)
        g = avg_tensor(flat_grad(loss_pi, pi_params))
        loss_pi_old = parallel.avg(loss_pi.item())

        # 2. x ~ H^-1 g. H v is the gradient of (grad KL . v): differentiate the KL once keeping the graph,
        # then once more for each v. The KL's value and gradient are 0 at the old parameters, but its
        # second derivative is not.
        grad_kl = flat_grad(compute_kl(data, pi_old), pi_params, create_graph=True)

        def hessian_vector_product(v):
            hv = flat_grad(grad_kl @ v, pi_params, retain_graph=True)
            return avg_tensor(hv) + damping_coeff * v

        x = conjugate_gradient(hessian_vector_product, g, cg_iters)

        # 3. The step that reaches KL = delta according to the quadratic model of the KL.
        full_step = torch.sqrt(2 * delta / (x @ hessian_vector_product(x) + EPS)) * x
        old_params = torch.cat([p.detach().reshape(-1) for p in pi_params])

        def try_step(fraction):
            """Move to ``old - fraction * full_step`` (loss is minus the objective); its (KL, loss)."""
            set_flat_params(pi_params, old_params - fraction * full_step)
            with torch.no_grad():
                return parallel.avg(compute_kl(data, pi_old).item()), parallel.avg(compute_loss_pi(data).item())

        if algo == "npg":
            kl, loss_pi_new = try_step(1.0)
        else:
            for j in range(backtrack_iters):
                kl, loss_pi_new = try_step(backtrack_coeff ** j)
                if kl <= delta and loss_pi_new <= loss_pi_old:
                    logger.log("Accepting new params at step %d of line search." % j)
                    break
            else:
                logger.log("Line search failed! Keeping old params.", color="yellow")
                j = backtrack_iters
                set_flat_params(pi_params, old_params)
                kl, loss_pi_new = 0.0, loss_pi_old
            logger.store(BacktrackIters=j)

        loss_v_old, loss_v_new = on_policy.fit_value_function(ac, vf_optimizer, data, train_v_iters)

        logger.store(LossPi=loss_pi_old, LossV=loss_v_old, KL=kl, Entropy=entropy,
                     DeltaLossPi=loss_pi_new - loss_pi_old, DeltaLossV=loss_v_new - loss_v_old)

    # Resume, if asked to: this comes after everything that draws random numbers, because the checkpoint
    # restores the random streams as they were at the end of the saved epoch.
    ckpt = logger.load_checkpoint(env=envs)
    start_epoch, clock = on_policy.restore_checkpoint(ckpt, ac=ac, vf_optimizer=vf_optimizer)

    for epoch in range(start_epoch, epochs):
        on_policy.collect_epoch(envs, ac, buf, logger, max_ep_len)
        update()

        if epoch % save_freq == 0 or epoch == epochs - 1:
            logger.save_state({"env": env}, None)
        on_policy.log_epoch(logger, epoch, (epoch + 1) * local_steps * parallel.num_procs(), clock.elapsed(),
                            extra_keys=("BacktrackIters",) if algo == "trpo" else ())
        logger.save_checkpoint(dict(epoch=epoch, elapsed_time=clock.elapsed(), ac=ac.state_dict(),
                                    vf_optimizer=vf_optimizer.state_dict()), env=envs)
    parallel.leave_group()
    return ac
