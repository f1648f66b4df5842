"""The one exception type that means "you, the user, can fix this".

Anything raised as :class:`UserError` is printed by the command-line tools as a single line
(``spinup_lite: error: <message>``) with exit code 2, never as a traceback. Library code raises it for
bad input: an unsupported action space, an unknown environment id, a run folder with nothing to load.
The message should say what is wrong *and* what to do about it.
"""


class UserError(ValueError):
    """A problem with the input that the user can fix; the message says how."""
