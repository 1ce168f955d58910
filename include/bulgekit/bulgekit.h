// bulgekit/bulgekit.h: every public header of the library, for a program that
// links bulgekit::bulgekit. A program that links one layer (bulgekit::format,
// ...) includes that layer's headers instead (README.md, "Layers").
#pragma once

#include "bulgekit/catalogue.h"
#include "bulgekit/catalogue_json.h"
#include "bulgekit/character.h"
#include "bulgekit/deformer.h"
#include "bulgekit/demo.h"
#include "bulgekit/diagnostic.h"
#include "bulgekit/editing.h"
#include "bulgekit/embedded.h"
#include "bulgekit/file_io.h"
#include "bulgekit/format.h"
#include "bulgekit/import.h"
#include "bulgekit/journal.h"
#include "bulgekit/merge.h"
#include "bulgekit/plot.h"
#include "bulgekit/profile.h"
#include "bulgekit/project.h"
#include "bulgekit/rebake.h"
#include "bulgekit/references.h"
#include "bulgekit/render.h"
#include "bulgekit/rig.h"
#include "bulgekit/scene.h"
#include "bulgekit/scene_render.h"
#include "bulgekit/server.h"
#include "bulgekit/thread_pool.h"
