"""Type stubs for the bulgekit module (docs/python.md)."""
import enum
import os
import pathlib
from typing import Callable, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str
PathLike = Union[str, os.PathLike[str]]

class BulgeError(Exception): ...
class CatalogueError(BulgeError): ...
class EditError(BulgeError): ...
class ConfirmationRequired(EditError):
    references: list[SceneReference]
class ProjectError(BulgeError): ...
class SceneError(BulgeError): ...
class DeformError(BulgeError): ...

# Catalogues

class Severity(enum.Enum):
    WARNING = ...
    ERROR = ...

class Diagnostic:
    severity: Severity
    line: int
    column: int
    offset: int
    message: str
    bulge: Optional[str]
    code: Optional[int]
    def format(self, file: str) -> str: ...

class Keypoint:
    p: float
    x: float
    y: float
    def __init__(self, p: float, x: float, y: float) -> None: ...

class Section:
    angle: int
    keypoints: list[Keypoint]
    def __init__(self, angle: int, keypoints: Sequence[Keypoint]) -> None: ...

class Definition:
    name: str
    code: int
    sections: list[Section]
    def __init__(self, name: str, code: int, sections: Sequence[Section]) -> None: ...
    def text(self) -> str: ...

class SkippedText:
    before: int
    text: str
    reason: Diagnostic

class Catalogue:
    definitions: list[Definition]
    skipped: list[SkippedText]
    def __init__(self) -> None: ...
    def find(self, code: int) -> Optional[Definition]: ...
    def check(self) -> Optional[str]: ...
    def text(self) -> str: ...
    def __len__(self) -> int: ...

class ReadResult:
    catalogue: Catalogue
    diagnostics: list[Diagnostic]
    ok: bool

class EditReport:
    code: int
    warnings: list[str]

def read_catalogue(text: str) -> ReadResult: ...
def read_catalogue_file(path: PathLike) -> ReadResult: ...
def write_catalogue(catalogue: Catalogue) -> str: ...
def save_catalogue_file(path: PathLike, catalogue: Catalogue) -> None: ...
def default_catalogue_text() -> str: ...
def format_number(value: float) -> str: ...
def add_definition(catalogue: Catalogue, name: str, code: Optional[int] = None,
                   like: Optional[int] = None, reserved: Sequence[int] = ()) -> EditReport: ...
def rename_definition(catalogue: Catalogue, code: int, name: str) -> EditReport: ...
def recode_definition(catalogue: Catalogue, code: int, new_code: int) -> EditReport: ...
def replace_definition(catalogue: Catalogue, code: int, definition: Definition) -> EditReport: ...
def set_section(catalogue: Catalogue, code: int, angle: int,
                keypoints: Sequence[Keypoint]) -> EditReport: ...
def remove_section(catalogue: Catalogue, code: int, angle: int) -> EditReport: ...
def set_keypoint(catalogue: Catalogue, code: int, angle: int, index: int,
                 keypoint: Keypoint) -> EditReport: ...
def add_keypoint(catalogue: Catalogue, code: int, angle: int, keypoint: Keypoint,
                 index: Optional[int] = None) -> EditReport: ...
def remove_keypoint(catalogue: Catalogue, code: int, angle: int, index: int) -> EditReport: ...
def remove_definition(catalogue: Catalogue, code: int) -> EditReport: ...
def parse_keypoints(text: str) -> list[Keypoint]: ...

# Projects

class SceneReference:
    scene: os.PathLike[str]
    joint: str
    code: int

class EditSummary:
    status: str
    warnings: list[str]
    diagnostics: list[Diagnostic]
    preserved_skipped: int

class Project:
    root: os.PathLike[str]
    misc_data: os.PathLike[str]
    wire: os.PathLike[str]
    catalogue_path: os.PathLike[str]
    errlog_path: os.PathLike[str]
    def __init__(self, root: PathLike) -> None: ...
    def load(self) -> ReadResult: ...
    def references(self, code: Optional[int] = None) -> list[SceneReference]: ...
    def edit(self, fn: Callable[[Catalogue], object], touched_codes: Sequence[int] = (),
             yes: bool = False) -> EditSummary: ...

def find_project(project_dir: Optional[PathLike] = None,
                 start: Optional[PathLike] = None) -> Project: ...
def init_project(dir: PathLike) -> Project: ...

# Scenes

class Bulge:
    code: int
    factor: float
    angle: float
    mirror: bool
    driver: str
    def __init__(self, code: int, factor: float = 1.0, angle: float = 90.0,
                 mirror: bool = False, driver: str = "") -> None: ...

class Joint:
    name: str
    node: int
    skin: int
    bulge: Optional[Bulge]

class Animation:
    name: str
    start: float
    duration: float
    times: list[float]

class Primitive:
    name: str
    node: int
    skin: int
    influences: int
    positions: npt.NDArray[np.float32]
    normals: npt.NDArray[np.float32]
    joints: npt.NDArray[np.uint16]
    weights: npt.NDArray[np.float32]
    indices: npt.NDArray[np.uint32]

class DeformedMesh:
    name: str
    positions: npt.NDArray[np.float32]
    normals: npt.NDArray[np.float32]

class BakeResult:
    animations: int
    samples: int
    max_displacement: float
    targets: list[dict[str, object]]

class Scene:
    name: str
    joints: list[Joint]
    animations: list[Animation]
    primitives: list[Primitive]
    def skeleton(self, skin: int) -> Skeleton: ...
    def pose(self, primitive: int, animation: Optional[str] = None,
             time: float = 0.0) -> npt.NDArray[np.float64]: ...
    def assign(self, joint: str, code: int, factor: float = 1.0, angle: float = 90.0,
               mirror: bool = False, driver: str = "") -> None: ...
    def unassign(self, joint: str) -> None: ...
    def save(self, path: PathLike) -> None: ...
    def bake(self, catalogue: Catalogue, fps: float = 0.0) -> BakeResult: ...
    def deform(self, catalogue: Catalogue, animation: Optional[str] = None,
               time: Optional[float] = None, frame: Optional[int] = None, fps: float = 24.0,
               threads: int = 0, bulges: bool = True) -> list[DeformedMesh]: ...

def load_scene(path: PathLike) -> Scene: ...
def demo_arm_scene() -> Scene: ...

# The deformer

class Skeleton:
    names: list[str]
    def __init__(self, names: Sequence[str], parents: Sequence[int],
                 inverse_binds: npt.ArrayLike, bulges: dict[str, Bulge] = ...) -> None: ...

class BoundMesh:
    vertex_count: int
    joint_count: int
    copied: list[str]
    diagnostics: list[Diagnostic]
    fields: list[dict[str, object]]
    def amounts(self, pose: npt.ArrayLike) -> npt.NDArray[np.float32]: ...
    def deform(self, pose: npt.ArrayLike, amounts: Optional[npt.ArrayLike] = None,
               out: Optional[npt.NDArray[np.float32]] = None,
               normals_out: Optional[npt.NDArray[np.float32]] = None) -> npt.NDArray[np.float32]: ...

def bind(skeleton: Skeleton, catalogue: Catalogue, positions: npt.ArrayLike,
         joints: npt.ArrayLike, weights: npt.ArrayLike, indices: Optional[npt.ArrayLike] = None,
         normals: Optional[npt.ArrayLike] = None, influences: int = 4,
         threads: int = 1) -> BoundMesh: ...

# Rebakes (docs/rebake.md)

class StaleReason:
    cause: str  # 'missing_output', 'no_provenance', 'tool_version', 'options',
                # 'scene_changed', 'definition_changed', 'definition_missing'
    message: str
    code: Optional[int]

class BakeTarget:
    project: pathlib.Path
    scene: pathlib.Path
    output: pathlib.Path
    reasons: list[StaleReason]
    stale: bool

class TargetBake:
    target: BakeTarget
    ok: bool
    diagnostics: list[Diagnostic]
    morph_targets: int
    keys: int

class RebakeResult:
    bakes: list[TargetBake]
    ok: bool

def stale_bakes(projects: Sequence[PathLike], *,
                output_pattern: str = "{project}/out/{name}_bulged.glb",
                tolerance: float = 0.001, fps: float = 0.0,
                quantize: bool = False) -> list[BakeTarget]: ...
def rebake(projects: Sequence[PathLike], *,
           output_pattern: str = "{project}/out/{name}_bulged.glb",
           tolerance: float = 0.001, fps: float = 0.0, quantize: bool = False, jobs: int = 0,
           progress: Optional[Callable[[int, int, pathlib.Path], object]] = None
           ) -> RebakeResult: ...
def bake_provenance(output: PathLike) -> Optional[dict[str, object]]: ...
