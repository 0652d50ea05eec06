"""jsPsych for the built experiment: fetched from the npm registry at pinned versions and
checked against the registry's sha512 integrity hashes, never copied into this repository.

The tarballs are cached (``$HLSTUDY_CACHE``, else ``$XDG_CACHE_HOME/hlstudy``, else
``~/.cache/hlstudy``; then ``npm/``), so a second build needs no network.  Offline, put the
``.tgz`` files (their names as in :data:`PACKAGES`' URLs) in a folder and pass it as
``source`` (``hlstudy experiment build --jspsych-from DIR``); they are checked the same way.
The registry can be a mirror: ``$HLSTUDY_NPM_REGISTRY``.
"""

from __future__ import annotations

import base64
import hashlib
import io
import json
import os
import tarfile
from dataclasses import dataclass
from pathlib import Path

from hlstudy.errors import HlstudyError

DEFAULT_REGISTRY = "https://registry.npmjs.org"


class JsPsychError(HlstudyError):
    """jsPsych could not be fetched, or what was fetched is not the pinned release."""


@dataclass(frozen=True)
class Package:
    """One pinned npm package and the files the experiment takes from it."""

    name: str
    version: str
    integrity: str
    files: tuple[tuple[str, str], ...]  # (path inside the tarball, file name in jspsych/)

    @property
    def tarball_name(self) -> str:
        """The registry's file name of the tarball.

        >>> [p.tarball_name for p in PACKAGES][:2]
        ['jspsych-8.2.3.tgz', 'plugin-html-button-response-2.1.0.tgz']
        """
        return f"{self.name.rsplit('/', 1)[-1]}-{self.version}.tgz"

    def url(self, registry: str = DEFAULT_REGISTRY) -> str:
        """The tarball's address on the registry.

        >>> PACKAGES[1].url()
        'https://registry.npmjs.org/@jspsych/plugin-html-button-response/-/plugin-html-button-response-2.1.0.tgz'
        """
        return f"{registry.rstrip('/')}/{self.name}/-/{self.tarball_name}"


def _plugin(name: str, integrity: str) -> Package:
    return Package(f"@jspsych/plugin-{name}", "2.1.0", integrity,
                   (("package/dist/index.browser.min.js", f"plugin-{name}.js"),))


#: The pinned releases (integrity as the registry's ``dist.integrity``).
PACKAGES = (
    Package("jspsych", "8.2.3",
            "sha512-jqKatUYHtDDxZgwNEkfyc9w11LLvDOCbfyTMg0J9a0WdCCUMOxlOYvCCk/o8fwH3sy4hTvAplQYhDg8XZ0SAeQ==",
            (("package/dist/index.browser.min.js", "jspsych.js"), ("package/css/jspsych.css", "jspsych.css"))),
    _plugin("html-button-response",
            "sha512-AhJPePA8s/ount+QYtqfgMtEkz7g+j+bnhQ9XqxfsnK2f5MdnlakYtpjxW9YgFx9y0Gs7yb7OZk1+omcKlzaEQ=="),
    _plugin("html-slider-response",
            "sha512-3EoNsz8LGF0JoyBG/UOsPZbvU31XzwE9G52Vhd7fOupFlSj/sspyEOjBlyveHUZRB5sWDRdN/JHDexSNr+KpiA=="),
    _plugin("survey-likert",
            "sha512-Mq5LKVVwwweCuaYx51z4Be4fWj+7jml8HtiTpC2oYkXfQ1Xqp+fWz+ejnTPYguB2/dPF/dMYL81GoIHAiCDyzQ=="),
    _plugin("survey-html-form",
            "sha512-jM9xSaojD7+xqL7yVjn7FUmboH3QAFBAaNOLBSUNJNQpGaJmGRtjrmlPggLp24Bnjd/jkjnThFj+z88Mgr67gQ=="),
)

#: jsPsych's licence (the MIT text of the jsPsych repository's license.txt); the npm
#: tarballs declare ``"license": "MIT"`` but carry no licence file.
LICENSE = """jsPsych and the jsPsych plugins in this folder are distributed under the MIT License.
{packages}
Source: https://github.com/jspsych/jsPsych (fetched from the npm registry by hlstudy,
each tarball checked against its sha512 integrity hash).

The MIT License (MIT)

Copyright (c) 2014-2018 Joshua R. de Leeuw

Permission is hereby granted, free of charge, to any person obtaining a copy
of this software and associated documentation files (the "Software"), to deal
in the Software without restriction, including without limitation the rights
to use, copy, modify, merge, publish, distribute, sublicense, and/or sell
copies of the Software, and to permit persons to whom the Software is
furnished to do so, subject to the following conditions:

The above copyright notice and this permission notice shall be included in all
copies or substantial portions of the Software.

THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND, EXPRESS OR
IMPLIED, INCLUDING BUT NOT LIMITED TO THE WARRANTIES OF MERCHANTABILITY,
FITNESS FOR A PARTICULAR PURPOSE AND NONINFRINGEMENT. IN NO EVENT SHALL THE
AUTHORS OR COPYRIGHT HOLDERS BE LIABLE FOR ANY CLAIM, DAMAGES OR OTHER
LIABILITY, WHETHER IN AN ACTION OF CONTRACT, TORT OR OTHERWISE, ARISING FROM,
OUT OF OR IN CONNECTION WITH THE SOFTWARE OR THE USE OR OTHER DEALINGS IN THE
SOFTWARE.
"""


def cache_dir() -> Path:
    """Where fetched tarballs are kept.

    >>> cache_dir().name
    'npm'
    """
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = os.environ.get("HLSTUDY_CACHE") or (Path(xdg) if xdg else Path.home() / ".cache") / "hlstudy"
    return Path(base) / "npm"


def integrity_of(data: bytes) -> str:
    """The npm integrity string (``sha512-`` + base64 digest) of some bytes.

    >>> integrity_of(b"")[:19]
    'sha512-z4PhNX7vuL3x'
    """
    return "sha512-" + base64.b64encode(hashlib.sha512(data).digest()).decode()


def _checked(package: Package, data: bytes, where: str) -> bytes:
    found = integrity_of(data)
    if found != package.integrity:
        raise JsPsychError(f"{where} is not {package.name} {package.version}: its sha512 integrity is {found}, "
                           f"the pinned release's is {package.integrity}; nothing was built")
    return data


def _download(url: str) -> bytes:
    import urllib.error
    import urllib.request

    try:
        with urllib.request.urlopen(url, timeout=60) as response:  # noqa: S310 - a pinned https address
            return response.read()
    except (urllib.error.URLError, OSError, TimeoutError) as exc:
        raise JsPsychError(f"could not download {url}: {getattr(exc, 'reason', exc)}; without access to the npm "
                           "registry, put the pinned .tgz files in a folder and pass --jspsych-from DIR (or set "
                           "HLSTUDY_NPM_REGISTRY to a mirror)") from None


def tarball(package: Package, *, source: Path | None = None, registry: str | None = None) -> bytes:
    """The package's tarball, checked: from ``source`` (a folder of .tgz files), else the
    cache, else the registry (then cached).

    >>> integrity_of(tarball(PACKAGES[0])) == PACKAGES[0].integrity
    True
    """
    from hlstudy.atomic import write_bytes_atomic

    if source is not None:
        path = Path(source) / package.tarball_name
        if not path.is_file():
            raise JsPsychError(f"{path} is missing: --jspsych-from needs "
                               f"{', '.join(p.tarball_name for p in PACKAGES)}")
        return _checked(package, path.read_bytes(), str(path))
    cached = cache_dir() / package.tarball_name
    if cached.is_file():
        data = cached.read_bytes()
        if integrity_of(data) == package.integrity:
            return data
    url = package.url(registry or os.environ.get("HLSTUDY_NPM_REGISTRY") or DEFAULT_REGISTRY)
    data = _checked(package, _download(url), url)
    try:
        write_bytes_atomic(cached, data)
    except OSError:
        pass  # a read-only home only costs a download next time
    return data


def _extract(package: Package, data: bytes) -> dict[str, bytes]:
    with tarfile.open(fileobj=io.BytesIO(data), mode="r:gz") as archive:
        manifest = json.loads(archive.extractfile("package/package.json").read())
        if (manifest.get("name"), manifest.get("version"), manifest.get("license")) != (package.name,
                                                                                          package.version, "MIT"):
            raise JsPsychError(f"{package.tarball_name}: package.json says {manifest.get('name')} "
                               f"{manifest.get('version')} ({manifest.get('license')}), not {package.name} "
                               f"{package.version} (MIT)")
        return {target: archive.extractfile(member).read() for member, target in package.files}


def jspsych_files(*, source: Path | None = None, registry: str | None = None) -> dict[str, bytes]:
    """The files of the experiment's ``jspsych/`` folder: the pinned scripts and style
    sheet, ``LICENSE.txt`` and ``versions.json`` (name, version, integrity, address).

    >>> sorted(jspsych_files())[:3]
    ['LICENSE.txt', 'jspsych.css', 'jspsych.js']
    """
    files: dict[str, bytes] = {}
    listed = []
    for package in PACKAGES:
        files.update(_extract(package, tarball(package, source=source, registry=registry)))
        listed.append({"name": package.name, "version": package.version, "integrity": package.integrity,
                       "tarball": package.url(), "files": [target for _, target in package.files]})
    packages = "".join(f"  {p['name']} {p['version']}\n" for p in listed)
    files["LICENSE.txt"] = LICENSE.format(packages=packages).encode()
    files["versions.json"] = (json.dumps(listed, indent=2) + "\n").encode()
    return files
