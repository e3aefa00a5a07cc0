list(APPEND CANOPY_DATASETS_SOURCES
  euroc/csv.cc
  euroc/euroc_reader.cc
  euroc/euroc_writer.cc
  euroc/sensor_yaml.cc
)
