# POSEMEND_GIT_REVISION, recorded in every model file (infer/model_file.h): the generated header
# posemend_git_revision.h, written now and refreshed on every build by the target
# posemend_git_revision (cmake/GitRevision.cmake says how, and why it stays cheap).
set(POSEMEND_GENERATED_DIR "${PROJECT_BINARY_DIR}/generated")
set(POSEMEND_GIT_REVISION_HEADER "${POSEMEND_GENERATED_DIR}/posemend_git_revision.h")
set(_posemend_revision_args -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${POSEMEND_GIT_REVISION_HEADER}
    -P ${PROJECT_SOURCE_DIR}/cmake/GitRevision.cmake)
file(MAKE_DIRECTORY "${POSEMEND_GENERATED_DIR}")
execute_process(COMMAND ${CMAKE_COMMAND} ${_posemend_revision_args} COMMAND_ERROR_IS_FATAL ANY)
add_custom_target(posemend_git_revision COMMAND ${CMAKE_COMMAND} ${_posemend_revision_args}
                  BYPRODUCTS ${POSEMEND_GIT_REVISION_HEADER} COMMENT "" VERBATIM)
