# install rules and a .deb (cpack -G DEB): the command, the runtime it compiles into every FMU,
# the FMI headers and the chart/simplify drivers (tools/); an installed kanefmu finds them at <prefix>/share/kanefmu
include(GNUInstallDirs)
install(TARGETS kanefmu RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${KANEFMU_SOURCE_DIR}/templates/ DESTINATION ${CMAKE_INSTALL_DATADIR}/kanefmu/templates
        FILES_MATCHING PATTERN "*.c" PATTERN "*.h" PATTERN "*.txt" PATTERN "*.map" PATTERN "*.md")
install(DIRECTORY ${KANEFMU_SOURCE_DIR}/src/cli/tools/ DESTINATION ${CMAKE_INSTALL_DATADIR}/kanefmu/tools
        FILES_MATCHING PATTERN "*.py" PATTERN "*.c")
install(DIRECTORY ${KANEFMU_SOURCE_DIR}/fmi_headers/ DESTINATION ${CMAKE_INSTALL_DATADIR}/kanefmu/fmi_headers
        FILES_MATCHING PATTERN "*.h")
install(FILES ${KANEFMU_SOURCE_DIR}/docs/model-format.md ${KANEFMU_SOURCE_DIR}/README.md
        DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY ${KANEFMU_SOURCE_DIR}/models/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/models
        FILES_MATCHING PATTERN "*.xml" PATTERN "*.md" PATTERN "*.py")

set(CPACK_PACKAGE_NAME kanefmu)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "kanefmu developers")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "multibody models to FMI 2.0 FMUs with Sayers' symbolic formalism (Kane's method)")
set(CPACK_GENERATOR DEB)
# kanefmu build runs the C compiler and links the static CVODE libraries into each FMU
set(CPACK_DEBIAN_PACKAGE_DEPENDS "gcc, libc6-dev, libsundials-dev, libxml2, libminizip1, zlib1g")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
include(CPack)
