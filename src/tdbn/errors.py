"""The errors a user can act on, which the command line prints as one line."""

from __future__ import annotations


def _user_errors() -> tuple[type[BaseException], ...]:
    from tdbn.acclaim import AcclaimError
    from tdbn.artifacts import ArtifactError
    from tdbn.cmu import DataSourceError
    from tdbn.config import ConfigError
    from tdbn.dataset import DatasetError

    errors: list[type[BaseException]] = [AcclaimError, ArtifactError, DataSourceError, ConfigError, DatasetError]
    try:
        from tdbn.rbm import TrainingDivergedError

        errors.append(TrainingDivergedError)
    except ImportError:  # the model modules are optional for the data commands
        pass
    return tuple(errors)


USER_ERRORS = _user_errors()
