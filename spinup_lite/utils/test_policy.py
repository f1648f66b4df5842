"""Watch a trained agent: load the policy saved in a run folder and run it in its environment.

From the command line::

    python -m spinup_lite.run test_policy data/installtest/installtest_s0            # window, 100 episodes
    python -m spinup_lite.run test_policy RUN_DIR -n 5 -nr                           # no window, just returns
    python -m spinup_lite.run test_policy RUN_DIR -n 3 --video agent.mp4             # record offscreen

From Python (e.g. for an environment the run folder cannot rebuild by itself)::

    from spinup_lite.utils.test_policy import load_policy, run_policy
    _, get_action = load_policy("data/myexp/myexp_s0")
    run_policy(my_env, get_action, num_episodes=5)

The environment is rebuilt from ``env.json`` (its Gymnasium id, kwargs and time limit) with
``gymnasium.make``; the policy from ``pyt_save/model.pt`` plus ``pyt_save/model_info.json``, without pickle.

Rendering notes:

* Gymnasium fixes the render mode when the env is made. The command makes it with ``render_mode='human'``
  for a window, ``'rgb_array'`` for ``--video``, and no render mode with ``-nr``.
* With no display (Linux without ``DISPLAY``/``WAYLAND_DISPLAY``, e.g. over ssh or in CI), or for an env
  with no human render mode, the command runs without a window and says so; ``--video`` still works.
* MuJoCo renders offscreen through EGL (or OSMesa): ``MUJOCO_GL=egl`` must be set *before* mujoco is
  imported. ``--video`` sets it on Linux for MuJoCo envs when it is unset; in your own scripts, set it
  yourself at the very top (``os.environ.setdefault("MUJOCO_GL", "egl")``). EGL needs the system
  libraries ``libegl1`` (plus ``libegl-mesa0`` for rendering on the CPU) on Debian/Ubuntu.
"""
import argparse
import json
import os
import os.path as osp
import sys
import tempfile
import time

import numpy as np
import torch

from spinup_lite.utils import write_errors
from spinup_lite.utils.errors import UserError
from spinup_lite.utils.logx import EpochLogger, colorize, load_actor_critic, make_env_from_json
from spinup_lite.utils.plot import has_display

VIDEO_FORMATS = (".gif", ".mp4")

# A GIF keeps every frame in memory until it is written; past this many frames recording stops (the
# episodes still run). MP4 frames go straight to the encoder, so MP4 has no such limit.
MAX_GIF_FRAMES = 2000


def _note(message):
    """Print a one-line remark the user should see (in yellow)."""
    print(colorize(message, "yellow", bold=True), flush=True)


def _how_to_pass_an_env(run_dir):
    return ("in Python, call `_, get_action = load_policy(%r)` and then `run_policy(your_env, get_action)` "
            "with an environment you make yourself" % run_dir)


# ----------------------------------------------------------------------------------------------------------
# Loading
# ----------------------------------------------------------------------------------------------------------

def check_run_dir(run_dir):
    """Raise UserError unless ``run_dir`` is a run folder with a saved model (pyt_save/model_info.json)."""
    if not osp.exists(run_dir):
        raise UserError("%s does not exist; give the path of a run folder (the one holding progress.txt)" % run_dir)
    if not osp.isdir(run_dir):
        raise UserError("%s is a file; give the path of a run folder (the one holding progress.txt)" % run_dir)
    if osp.exists(osp.join(run_dir, "pyt_save", "model_info.json")):
        return
    inside = sorted(root for root, _, files in os.walk(run_dir) if "model_info.json" in files)
    runs = [osp.dirname(root) for root in inside if osp.basename(root) == "pyt_save"]
    if runs:
        raise UserError("%s is not a run folder itself but contains %d: %s; pass one of them"
                        % (run_dir, len(runs), ", ".join(runs[:5]) + (", ..." if len(runs) > 5 else "")))
    raise UserError("%s is not a run folder: it has no pyt_save/model_info.json (saved by the training run's "
                    "logger.setup_pytorch_saver and save_state)" % run_dir)


def _normalize_itr(itr):
    """'last', None and -1 (the command-line default) all mean the latest snapshot; else an int >= 0."""
    if itr in ("last", None) or (isinstance(itr, (int, np.integer)) and itr < 0):
        return "last"
    return int(itr)


def load_get_action(run_dir, itr="last", deterministic=False):
    """Load the saved actor-critic and wrap it as ``get_action(obs: np.ndarray) -> np.ndarray``.

    The action is the policy's own, not yet clipped to the action bounds: :func:`run_policy` clips it
    (see :func:`action_for_env`), as training does, when it steps the environment.

    Args:
        run_dir (str): the run folder.
        itr ('last', -1 or int): which snapshot (``pyt_save/model{itr}.pt``); 'last' or -1 is the latest.
        deterministic (bool): ask the policy for its mode / mean action instead of sampling (matters for
            stochastic policies, e.g. SAC's evaluation policy).
    """
    check_run_dir(run_dir)
    actor_critic = load_actor_critic(run_dir, _normalize_itr(itr))

    def get_action(obs):
        obs = torch.as_tensor(np.asarray(obs), dtype=torch.float32)
        return actor_critic.act(obs, deterministic=deterministic)

    return get_action


def read_env_description(run_dir):
    """The dict saved in ``run_dir/env.json`` ({"id", "kwargs", "max_episode_steps"}), or None if absent."""
    path = osp.join(run_dir, "env.json")
    if not osp.exists(path):
        return None
    with open(path) as f:
        return json.load(f)


def rebuild_env(run_dir, render_mode=None):
    """Make the environment described by ``run_dir/env.json``.

    Returns:
        ``(env, None)`` on success, ``(None, reason)`` when it cannot be made; ``reason`` is a sentence
        saying why (no env.json, an id that is not registered, a missing dependency, ...).
    """
    desc = read_env_description(run_dir)
    if desc is None:
        return None, "%s has no env.json (the training run did not save its environment)" % run_dir
    try:
        env = make_env_from_json(desc, render_mode=render_mode)
    except Exception as err:  # noqa: BLE001 - gym.make can fail in many ways; all mean "cannot rebuild"
        import gymnasium as gym

        reason = "cannot make the environment %r saved in %s: %s" % (
            desc.get("id"), osp.join(run_dir, "env.json"), str(err).strip().splitlines()[0] if str(err) else err)
        if isinstance(err, (gym.error.NameNotFound, gym.error.NamespaceNotFound, gym.error.VersionNotFound)):
            reason = reason.rstrip(".") + " (if your own package registers it, import that package first)"
        return None, reason
    return env, None


def load_policy(run_dir, itr="last", deterministic=False, render_mode=None):
    """Load a run's policy and, when possible, its environment.

    Args:
        run_dir (str): the run folder (holding progress.txt, env.json and pyt_save/).
        itr ('last', -1 or int): which saved snapshot to load.
        deterministic (bool): make ``get_action`` return the policy's mode / mean action.
        render_mode (str or None): passed to ``gymnasium.make`` when rebuilding the env ('human',
            'rgb_array' or None).

    Returns:
        ``(env, get_action)``: ``env`` is None (with a printed warning) when env.json is missing or the env
        cannot be made; ``get_action(obs: np.ndarray) -> np.ndarray`` gives the action for one observation.
    """
    get_action = load_get_action(run_dir, itr, deterministic)
    env, problem = rebuild_env(run_dir, render_mode)
    if env is None:
        _note("Warning: %s. Make the environment yourself and pass it to run_policy." % problem)
    return env, get_action


# ----------------------------------------------------------------------------------------------------------
# Video
# ----------------------------------------------------------------------------------------------------------

def check_video_path(path):
    """Raise UserError unless ``path`` ends in a supported video extension (.gif or .mp4)."""
    if osp.splitext(path)[1].lower() not in VIDEO_FORMATS:
        raise UserError("cannot record a video as %r; use a file name ending in .gif or .mp4" % path)


class VideoRecorder:
    """Collect RGB frames (``[height, width, 3]`` uint8 arrays) and write them as a GIF or an MP4.

    MP4 frames are streamed to ffmpeg (through the ``imageio-ffmpeg`` package) as they come; GIF frames
    are palette-reduced (1 byte per pixel) and kept until :meth:`close` writes the file with Pillow.
    """

    def __init__(self, path, fps):
        check_video_path(path)
        self.path = path
        self.fps = float(fps)
        self.is_gif = path.lower().endswith(".gif")
        self.n_frames = 0
        self._gif_frames = []
        self._ffmpeg = None
        self._warned_full = False
        folder = osp.dirname(osp.abspath(path))
        with write_errors.writing(folder, "no video was recorded", "{when}, run test_policy again"):
            os.makedirs(folder, exist_ok=True)

    def add(self, frame):
        """Append one frame; ``frame`` is what ``env.render()`` returns in 'rgb_array' mode."""
        if frame is None:
            raise UserError("env.render() returned no image; make the environment with render_mode='rgb_array' "
                            "to record a video")
        frame = np.ascontiguousarray(frame, dtype=np.uint8)
        if self.is_gif:
            self._add_gif_frame(frame)
        else:
            self._add_mp4_frame(frame)

    def _add_gif_frame(self, frame):
        from PIL import Image

        if len(self._gif_frames) >= MAX_GIF_FRAMES:
            if not self._warned_full:
                _note("Note: the GIF stops at %d frames (it is kept in memory); the remaining episodes run "
                      "unrecorded. Record fewer episodes (-n) or use .mp4." % MAX_GIF_FRAMES)
                self._warned_full = True
            return
        self._gif_frames.append(Image.fromarray(frame).convert("P", palette=Image.Palette.ADAPTIVE))
        self.n_frames += 1

    def _add_mp4_frame(self, frame):
        if self._ffmpeg is None:
            try:
                import imageio_ffmpeg
            except ImportError:
                raise UserError("writing .mp4 needs the imageio-ffmpeg package (pip install imageio-ffmpeg); "
                                "or record a .gif instead")
            height, width = frame.shape[:2]
            # H.264 in the common yuv420p format needs even sizes; macro_block_size=2 pads to them at most.
            self._ffmpeg = imageio_ffmpeg.write_frames(self.path, (width, height), fps=self.fps,
                                                       macro_block_size=2, ffmpeg_log_level="error")
            self._ffmpeg.send(None)       # start the generator (and the ffmpeg process)
        self._ffmpeg.send(frame)
        self.n_frames += 1

    def close(self):
        """Write (GIF) or finish (MP4) the file. Returns the number of frames in it."""
        if self.is_gif and self._gif_frames:
            duration_ms = int(round(1000.0 / self.fps))
            first, rest = self._gif_frames[0], self._gif_frames[1:]
            with write_errors.writing_in_place(self.path, "the episodes ran, but their video was not kept",
                                               "{when}, run test_policy again"):
                first.save(self.path, save_all=True, append_images=rest, duration=duration_ms, loop=0)
            self._gif_frames = []
        elif self._ffmpeg is not None:
            self._ffmpeg.close()
            self._ffmpeg = None
        return self.n_frames


# ----------------------------------------------------------------------------------------------------------
# Running
# ----------------------------------------------------------------------------------------------------------

def default_log_dir():
    """A new folder for the log of test episodes: ``<tmp>/experiments/test_policy-<time>-<pid>``.

    One per process and second, because a Logger locks its folder and two evaluations may start together.
    """
    return osp.join(tempfile.gettempdir(), "experiments", "test_policy-%d-%d" % (int(time.time()), os.getpid()))


def action_for_env(action_space):
    """The function that turns a policy's action into the one given to ``env.step``.

    For a ``Box`` space, ``np.clip(action, low, high)``: exactly what the on-policy training loop
    (:func:`spinup_lite.algos.on_policy.collect_epoch`) sends to the environment. Any other action goes
    through unchanged.
    """
    from gymnasium import spaces

    if not isinstance(action_space, spaces.Box):
        return lambda action: action
    low, high = action_space.low, action_space.high
    return lambda action: np.clip(action, low, high)


def run_policy(env, get_action, max_ep_len=None, num_episodes=100, render=True, video=None, seed=None,
               output_dir=None):
    """Run ``num_episodes`` episodes of ``get_action`` in ``env``, print and log their returns.

    Actions for a ``Box`` action space are clipped to its bounds before ``env.step``, as the training loop
    of VPG, TRPO and PPO does: their Gaussian policies are unbounded, and an environment whose cost uses the
    raw action (MuJoCo's control cost) would otherwise score the policy below its training returns. The
    actions of DDPG, TD3 and SAC are within the bounds already, so for them the clip changes nothing.

    Args:
        env: a Gymnasium environment. Its render mode was fixed when it was made: 'human' shows a window
            (whatever ``render``), 'rgb_array' is needed for ``video``.
        get_action: ``get_action(obs: np.ndarray) -> action`` (e.g. from :func:`load_policy`).
        max_ep_len (int or None): cut episodes after this many steps; None or 0 means only the env's own
            termination and time limit end an episode.
        num_episodes (int): how many episodes to run.
        render (bool): False says you do not want a window; with an env made without render_mode='human',
            True has no effect (a note says so).
        video (str or None): record every frame of every episode to this .gif or .mp4 file; needs an env
            made with ``render_mode='rgb_array'``.
        seed (int or None): seed for the first ``env.reset``, the action space and torch (stochastic
            policies), for a repeatable run.
        output_dir (str or None): where the logger writes the test episodes' progress.txt (None: a new
            folder ``experiments/test_policy-<time>-<pid>`` in the system's temporary folder).

    Returns:
        ``(returns, lengths)``: lists of the episodes' total rewards and numbers of steps.
    """
    if env is None:
        raise UserError("there is no environment to run the policy in (it could not be rebuilt from the run "
                        "folder); make one yourself: `_, get_action = load_policy(run_dir)` then "
                        "`run_policy(your_env, get_action)`")
    if int(num_episodes) < 1:
        raise UserError("num_episodes (-n) must be at least 1, got %r" % num_episodes)
    render_mode = getattr(env, "render_mode", None)
    recorder = None
    if video is not None:
        check_video_path(video)
        if render_mode != "rgb_array":
            raise UserError("recording a video needs an environment made with render_mode='rgb_array', this "
                            "one has render_mode=%r" % render_mode)
        recorder = VideoRecorder(video, env.metadata.get("render_fps") or 30)
    elif render and render_mode != "human":
        _note("Note: the environment was made with render_mode=%r, so no window opens; make it with "
              "render_mode='human' to watch" % render_mode)

    if seed is not None:
        torch.manual_seed(seed)
        env.action_space.seed(seed)
    logger = EpochLogger(output_dir=output_dir or default_log_dir())
    to_env = action_for_env(env.action_space)
    returns, lengths = [], []
    obs, _ = env.reset(seed=seed)
    episode_return, episode_length = 0.0, 0
    if recorder is not None:
        recorder.add(env.render())
    try:
        while len(returns) < num_episodes:
            obs, reward, terminated, truncated, _ = env.step(to_env(get_action(obs)))
            episode_return += float(reward)
            episode_length += 1
            if recorder is not None:
                recorder.add(env.render())
            if terminated or truncated or (max_ep_len and episode_length >= max_ep_len):
                logger.store(EpRet=episode_return, EpLen=episode_length)
                print("Episode %d \t EpRet %.3f \t EpLen %d" % (len(returns), episode_return, episode_length),
                      flush=True)
                returns.append(episode_return)
                lengths.append(episode_length)
                if len(returns) < num_episodes:
                    obs, _ = env.reset()
                    episode_return, episode_length = 0.0, 0
                    if recorder is not None:
                        recorder.add(env.render())
    finally:
        if recorder is not None:
            n_frames = recorder.close()
            print(colorize("Saved %d frames to %s" % (n_frames, video), "green", bold=True))
    logger.log_tabular("EpRet", with_min_and_max=True)
    logger.log_tabular("EpLen", average_only=True)
    logger.dump_tabular()
    return returns, lengths


# ----------------------------------------------------------------------------------------------------------
# Command line
# ----------------------------------------------------------------------------------------------------------

def _env_entry_point(env_id):
    """The registered entry point of ``env_id`` as a string (no env module is imported), or None."""
    import gymnasium as gym

    try:
        entry_point = gym.spec(env_id).entry_point
    except Exception:  # noqa: BLE001 - an unknown id is reported later, when the env is made
        return None
    return entry_point if isinstance(entry_point, str) else getattr(entry_point, "__module__", None)


def prepare_mujoco_offscreen(env_id):
    """Set ``MUJOCO_GL=egl`` for offscreen MuJoCo rendering on Linux when it is unset (before mujoco loads)."""
    entry_point = _env_entry_point(env_id) or ""
    if not sys.platform.startswith("linux") or "mujoco" not in entry_point or "MUJOCO_GL" in os.environ:
        return
    os.environ["MUJOCO_GL"] = "egl"
    if "mujoco" in sys.modules:
        _note("Note: set MUJOCO_GL=egl for offscreen rendering, but mujoco was already imported; if recording "
              "fails, run again with MUJOCO_GL=egl set in the shell")
    else:
        _note("Note: set MUJOCO_GL=egl so that MuJoCo renders offscreen")


def _human_render_supported(env_id):
    """False when the env's metadata lists render modes without 'human'; True when it does or is unknown."""
    from gymnasium.envs.registration import load_env_creator

    entry_point = _env_entry_point(env_id)
    if entry_point is None:
        return True
    try:
        creator = load_env_creator(entry_point) if ":" in entry_point else None
    except Exception:  # noqa: BLE001 - let gym.make report import problems
        return True
    modes = getattr(creator, "metadata", {}).get("render_modes")
    return modes is None or "human" in modes


def choose_render_mode(env_id, window, video):
    """The render mode to make the env with: 'rgb_array' for a video, 'human' for a window, else None."""
    if video is not None:
        return "rgb_array"
    if not window:
        return None
    if not has_display():
        _note("Note: no display found (DISPLAY/WAYLAND_DISPLAY unset), so running without a window; use "
              "--video FILE to record the episodes instead")
        return None
    if not _human_render_supported(env_id):
        _note("Note: %s has no 'human' render mode, so running without a window; use --video FILE" % env_id)
        return None
    return "human"


def build_parser():
    parser = argparse.ArgumentParser(
        prog="python -m spinup_lite.run test_policy",
        description="Run a trained policy from a run folder: print episode returns, show or record them.")
    parser.add_argument("path", help="run folder (the one holding progress.txt, env.json and pyt_save/)")
    parser.add_argument("-l", "--len", type=int, default=0,
                        help="maximum episode length; 0 = only the env's own end and time limit")
    parser.add_argument("-n", "--episodes", type=int, default=100, help="number of episodes")
    parser.add_argument("-nr", "--norender", action="store_true", help="do not open a window")
    parser.add_argument("-i", "--itr", type=int, default=-1,
                        help="snapshot to load (pyt_save/model{ITR}.pt); -1 = the latest")
    parser.add_argument("-d", "--deterministic", action="store_true",
                        help="use the policy's mode / mean action (the right evaluation policy for SAC)")
    parser.add_argument("--video", metavar="FILE", help="record the episodes offscreen to FILE (.gif or .mp4); "
                                                        "implies no window")
    parser.add_argument("--seed", type=int, default=None, help="seed the environment and policy sampling")
    return parser


def main(argv=None):
    """The ``test_policy`` command: ``argv`` are its arguments (without the program name)."""
    args = build_parser().parse_args(argv)
    if args.len < 0:
        raise UserError("-l/--len must be 0 (no limit) or a positive number of steps, got %d" % args.len)
    if args.episodes < 1:
        raise UserError("-n/--episodes must be at least 1, got %d" % args.episodes)
    if args.video is not None:
        check_video_path(args.video)
    get_action = load_get_action(args.path, args.itr, args.deterministic)
    desc = read_env_description(args.path)
    if desc is None:
        raise UserError("%s has no env.json, so its environment cannot be rebuilt; %s"
                        % (args.path, _how_to_pass_an_env(args.path)))
    if args.video is not None:
        prepare_mujoco_offscreen(desc["id"])
    render_mode = choose_render_mode(desc["id"], window=not args.norender, video=args.video)
    env, problem = rebuild_env(args.path, render_mode)
    if env is not None and render_mode == "human":
        # In 'human' mode the first reset opens the window; a missing pygame/glfw fails right here.
        try:
            env.reset(seed=args.seed)
        except Exception as err:  # noqa: BLE001 - any failure to open a window means: run without one
            problem = str(err).strip().splitlines()[0] if str(err).strip() else repr(err)
            try:
                env.close()
            except Exception:  # noqa: BLE001 - a half-opened viewer may fail to close as well
                pass
            env = None
    if env is None and render_mode == "human":
        _note("Note: could not open a window (%s); running without one" % problem)
        render_mode = None
        env, problem = rebuild_env(args.path, None)
    if env is None:
        raise UserError("%s; %s" % (problem, _how_to_pass_an_env(args.path)))
    try:
        return run_policy(env, get_action, max_ep_len=args.len or None, num_episodes=args.episodes,
                          render=render_mode == "human", video=args.video, seed=args.seed)
    finally:
        env.close()


if __name__ == "__main__":
    try:
        main(sys.argv[1:])
    except UserError as err:
        print("spinup_lite: error: %s" % err, file=sys.stderr)
        sys.exit(2)
