# The Blender add-on as the zip Blender installs (Edit › Preferences › Add-ons › Install):
# build/bulgekit_blender.zip, one folder bulgekit_blender/ of Python modules
# (docs/blender.md). Part of the default build; `make blender-addon` builds it alone.
file(GLOB BULGEKIT_BLENDER_MODULES CONFIGURE_DEPENDS
     RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/bulgekit_blender/*.py)
list(SORT BULGEKIT_BLENDER_MODULES)
set(BULGEKIT_BLENDER_ZIP ${PROJECT_BINARY_DIR}/bulgekit_blender.zip)
list(TRANSFORM BULGEKIT_BLENDER_MODULES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/
     OUTPUT_VARIABLE BULGEKIT_BLENDER_SOURCES)
add_custom_command(
  OUTPUT ${BULGEKIT_BLENDER_ZIP}
  COMMAND ${CMAKE_COMMAND} -E rm -f ${BULGEKIT_BLENDER_ZIP}
  COMMAND ${CMAKE_COMMAND} -E tar cf ${BULGEKIT_BLENDER_ZIP} --format=zip -- ${BULGEKIT_BLENDER_MODULES}
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  DEPENDS ${BULGEKIT_BLENDER_SOURCES}
  COMMENT "Packing the Blender add-on into bulgekit_blender.zip"
  VERBATIM)
add_custom_target(blender-addon ALL DEPENDS ${BULGEKIT_BLENDER_ZIP})
