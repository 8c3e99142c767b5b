"""``synthetic:CATEGORY[/INSTANCE][@SESSION]``: showings rendered on the fly by vision.synthetic."""

from __future__ import annotations

from collections.abc import Iterator

from vision.frame import RGBDFrame
from vision.sources.base import Source, SourceError
from vision.sources.spec import SyntheticSpec
from vision.synthetic import CatalogError, ShowingConfig, iter_showing, load_catalog
from vision.synthetic.scene import load_session


class SyntheticSource(Source):
    """One showing (``n_frames`` frames), or showing after showing with new seeds when ``loop``."""

    def __init__(
        self,
        category: str,
        instance: int = 1,
        session: int = 1,
        n_frames: int = 30,
        seed: int = 0,
        loop: bool = False,
        config: ShowingConfig | None = None,
    ) -> None:
        self.category, self.instance, self.session = category, instance, session
        self.n_frames, self.seed, self.loop, self.config = n_frames, seed, loop, config
        try:  # fail at open time, not at the first frame
            catalog = load_catalog()
            if category != "empty":
                catalog.category(category).instance(instance)
            load_session(catalog, session)
        except CatalogError as exc:
            raise SourceError(f"{SyntheticSpec(category, instance, session)}: {exc}") from None

    @classmethod
    def from_spec(cls, spec: str, **options: object) -> SyntheticSource:
        parsed = SyntheticSpec.parse(spec)
        return cls(parsed.category, parsed.instance, parsed.session, **options)  # type: ignore[arg-type]

    def frames(self) -> Iterator[RGBDFrame]:
        seed, offset = self.seed, 0.0
        while True:
            last = 0.0
            for frame in iter_showing(
                self.category, self.instance, self.session, self.n_frames, seed, self.config
            ):
                frame.stamp += offset
                last = frame.stamp
                yield frame
            if not self.loop:
                return
            seed, offset = seed + 1, last + 1.0 / 15.0
