# Campaigns of DEM points (issue 13): the spec, the start-up transient, one point's run, the output
# folder (per-point results, points.csv, campaign.h5). The MPI layer lives in the tool (tools/).
file(GLOB RHEOVANE_CAMPAIGN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
rheovane_add_layer(campaign SOURCES ${RHEOVANE_CAMPAIGN_SOURCES}
  DEPS rheovane::dem rheovane::analysis tomlplusplus::tomlplusplus
  PRIVATE_DEPS rheovane::hdf5 fmt::fmt nlohmann_json::nlohmann_json)
