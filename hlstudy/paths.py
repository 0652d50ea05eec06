"""Where a project's folders are: one place, so no module guesses a path of its own.

A *project* is a folder with ``demonstrations/``, ``ratings/``, ``questionnaires/`` and
``figures/`` (this repository is one).  The root is the current directory unless
``HLSTUDY_ROOT`` says otherwise; the dataset folder can be moved with ``HLSTUDY_DATA_DIR``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

GENERATED_PREFIX = "RL_"  # the published generated files are RL_<Letter>_<Case>.csv


def project(root: str | Path | None = None) -> ProjectPaths:
    """The folders of a project: the one around the current folder (see
    :meth:`ProjectPaths.discover`), or the one rooted at ``root``.

    >>> import hlstudy as hl
    >>> (hl.project().ratings / "simulated-paper").is_dir()
    True
    """
    return ProjectPaths.of(root)


@dataclass(frozen=True)
class ProjectPaths:
    """The folders of one project.

    >>> ProjectPaths.at("/tmp/p").ratings
    PosixPath('/tmp/p/ratings')
    """

    root: Path
    demonstrations: Path

    @classmethod
    def at(cls, root: str | Path, demonstrations: str | Path | None = None) -> ProjectPaths:
        """Paths of the project rooted at ``root`` (dataset in ``root/demonstrations``)."""
        root = Path(root)
        return cls(root=root, demonstrations=Path(demonstrations or root / "demonstrations"))

    @classmethod
    def discover(cls, start: str | Path = ".") -> ProjectPaths:
        """The project around ``start``: ``$HLSTUDY_ROOT`` if set, else the nearest folder at
        or above ``start`` holding ``ratings/`` and ``questionnaires/`` (so a notebook in
        ``notebooks/`` finds the repository); ``$HLSTUDY_DATA_DIR`` moves the dataset.

        >>> import os, tempfile
        >>> project = Path(tempfile.mkdtemp())
        >>> for name in ("ratings", "questionnaires", "notebooks"):
        ...     (project / name).mkdir()
        >>> "HLSTUDY_ROOT" in os.environ or ProjectPaths.discover(project / "notebooks").root == project
        True
        """
        import os

        data = os.environ.get("HLSTUDY_DATA_DIR") or None
        if os.environ.get("HLSTUDY_ROOT"):
            return cls.at(os.environ["HLSTUDY_ROOT"], data)
        here = Path(start).resolve()
        for folder in (here, *here.parents):
            if (folder / "ratings").is_dir() and (folder / "questionnaires").is_dir():
                return cls.at(folder, data)
        return cls.at(here, data)

    @classmethod
    def of(cls, project: str | Path | ProjectPaths | None = None) -> ProjectPaths:
        """``project`` itself, the project rooted at a folder, or (None) :meth:`discover`'s.

        >>> ProjectPaths.of("/tmp/p").root, ProjectPaths.of(ProjectPaths.at("/q")).root
        (PosixPath('/tmp/p'), PosixPath('/q'))
        """
        if isinstance(project, ProjectPaths):
            return project
        return cls.discover() if project is None else cls.at(project)

    @property
    def human(self) -> Path:
        """Folder of the 52 human demonstration CSV files."""
        return self.demonstrations / "human"

    @property
    def generated(self) -> Path:
        """Folder of the 52 generated (GMM+GMR) trajectory CSV files."""
        return self.demonstrations / "generated"

    def human_file(self, char_id: str) -> Path:
        """The human demonstration file of a character (``human/<id>.csv``).

        >>> ProjectPaths.at("/tmp/p").human_file("B_Uppercase")
        PosixPath('/tmp/p/demonstrations/human/B_Uppercase.csv')
        """
        return self.human / f"{char_id}.csv"

    def generated_file(self, char_id: str) -> Path:
        """The published generated trajectory of a character (``generated/RL_<id>.csv``).

        >>> ProjectPaths.at("/tmp/p").generated_file("B_Uppercase").name
        'RL_B_Uppercase.csv'
        """
        return self.generated / f"{GENERATED_PREFIX}{char_id}.csv"

    @property
    def ratings(self) -> Path:
        """Folder of rating cohorts (``ratings/<cohort>/``: ratings, questionnaire, provenance)."""
        return self.root / "ratings"

    @property
    def questionnaires(self) -> Path:
        """Folder of the questionnaire codebook (the answers live in each cohort's folder)."""
        return self.root / "questionnaires"

    @property
    def codebook(self) -> Path:
        """The questionnaire codebook (``questionnaires/codebook.toml``)."""
        return self.questionnaires / "codebook.toml"

    @property
    def figures(self) -> Path:
        """Output folder of tables, figures and the report."""
        return self.root / "figures"
