"""The progress display of a grid: a table of where its runs stand before the launch, a line per run that
comes back, and an estimate of the training time left. Part of :mod:`spinup_lite.utils.run_utils`.
"""
from spinup_lite.utils import run_lock
from spinup_lite.utils.grid_runs import RUN_DONE, RUN_NEW, RUN_PARTIAL, RUN_RUNNING


def _duration(seconds):
    """``'0.4 s'``, ``'45 s'``, ``'12 min'``, ``'3.4 h'``, ``'2.1 days'``."""
    if seconds < 10:
        return "%.1f s" % seconds
    if seconds < 90:
        return "%d s" % round(seconds)
    if seconds < 90 * 60:
        return "%d min" % round(seconds / 60)
    if seconds < 48 * 3600:
        return "%.1f h" % (seconds / 3600)
    return "%.1f days" % (seconds / 86400)


class _Progress:
    """Prints where the runs stand: a table before the launch, and a line each time a run comes back.

    The training time left is estimated from measured epochs: a run's own seconds per epoch, else the mean
    of the runs of the same name (its other seeds), else of the runs of the same function. Runs with nothing
    measured yet are left out of the estimate, which then says so.
    """

    def __init__(self, runs, at_once):
        self.runs, self.at_once = runs, at_once
        self.outcomes = {}   # index in runs -> outcome word
        self.failures = []   # (run, message, returncode)

    def _seconds_left(self, indices):
        measured = {}
        for run in self.runs:
            if run.seconds_per_epoch:
                for key in (("name", run.name), ("function", _function_name(run.function))):
                    measured.setdefault(key, []).append(run.seconds_per_epoch)
        total, complete = 0.0, True
        for index in indices:
            run = self.runs[index]
            left = run.epochs_left()
            if left == 0:
                continue
            same_name = measured.get(("name", run.name))
            same_function = measured.get(("function", _function_name(run.function)))
            per_epoch = run.seconds_per_epoch or _mean(same_name) or _mean(same_function)
            if left is None or per_epoch is None:
                complete = False
                continue
            total += left * per_epoch
        return total, complete

    def _estimate(self, indices):
        seconds, complete = self._seconds_left(indices)
        if not complete and not seconds:
            return "no estimate of the time left until an epoch has been measured"
        if complete and not seconds:
            return "nothing left to train"
        text = "about %s of training left" % _duration(seconds)
        if self.at_once > 1 and seconds:
            text += " (about %s with %d at a time)" % (_duration(seconds / self.at_once), self.at_once)
        if not complete:
            text += ", not counting the runs with no epoch measured yet"
        return text

    def print_table(self, title):
        """One line per run (done, running or left, with epochs, time per epoch and time left), a summary."""
        width = max(len(run.label) for run in self.runs)
        lines = [title]
        for index, run in enumerate(self.runs):
            word = {RUN_DONE: "done", RUN_RUNNING: "running"}.get(run.state, "left")
            epochs = "%d/%s epochs" % (run.epochs_done, "?" if run.epochs is None else run.epochs)
            details = []
            if run.seconds_per_epoch:
                details.append("%s per epoch" % _duration(run.seconds_per_epoch))
            if run.state == RUN_RUNNING:
                pid, _ = run_lock.read_holder(run.output_dir)
                details.append("by process %s" % pid if pid else "by another process")
            elif run.state == RUN_PARTIAL:
                details.append("continues from its checkpoint")
            if run.state != RUN_DONE:
                seconds, complete = self._seconds_left([index])
                if complete:
                    details.append("about %s left" % _duration(seconds))
            lines.append(("  %-7s  %s  %-16s %s" % (word, run.label.ljust(width), epochs, ", ".join(details))).rstrip())
        states = [run.state for run in self.runs]
        lines.append("%d done, %d running elsewhere, %d left (%d to continue from a checkpoint); %s."
                     % (states.count(RUN_DONE), states.count(RUN_RUNNING),
                        states.count(RUN_NEW) + states.count(RUN_PARTIAL), states.count(RUN_PARTIAL),
                        self._estimate(range(len(self.runs)))))
        print("\n".join(lines), flush=True)

    def report(self, index, outcome, message=None, seconds=None, returncode=1):
        """A run came back: print one line with its outcome and where the whole grid stands."""
        run = self.runs[index]
        self.outcomes[index] = outcome
        if outcome == "failed":
            self.failures.append((run, message, returncode))
        waiting = [i for i in range(len(self.runs)) if i not in self.outcomes]
        for i in waiting:
            self.runs[i].refresh()
        words = list(self.outcomes.values())
        done = sum(words.count(word) for word in ("finished", "resumed", "done"))
        # A run waiting its turn whose folder is locked is being trained now, by one of our workers or not.
        running = words.count("running") + sum(self.runs[i].state == RUN_RUNNING for i in waiting)
        how = {"finished": "finished", "resumed": "finished (continued from its checkpoint)",
               "done": "was done already", "running": "is running in another process: left alone",
               "failed": "FAILED"}[outcome]
        took = " in %s" % _duration(seconds) if seconds is not None and outcome in ("finished", "resumed") else ""
        print("[%d/%d] %s %s%s. %d done, %d running, %d left, %d failed; %s." % (
            len(self.outcomes), len(self.runs), run.label, how, took, done, running,
            len(self.runs) - done - running - words.count("failed"), words.count("failed"),
            self._estimate(waiting)), flush=True)
        if message:
            print("  %s" % message, flush=True)


def _mean(values):
    return sum(values) / len(values) if values else None


def _function_name(function):
    return "%s.%s" % (getattr(function, "__module__", "?"), getattr(function, "__qualname__", repr(function)))
