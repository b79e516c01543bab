# Pure numerics: omega estimation, Welch PSD (FFTW), peaks, transitions, theory lines.
file(GLOB RHEOVANE_ANALYSIS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
rheovane_add_layer(analysis SOURCES ${RHEOVANE_ANALYSIS_SOURCES} PRIVATE_DEPS PkgConfig::FFTW3)
