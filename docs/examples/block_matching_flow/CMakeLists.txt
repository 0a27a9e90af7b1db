# An optical-flow plugin built outside the beeloop tree, against the
# installed package, exactly as a researcher would build one.
cmake_minimum_required(VERSION 3.25)
project(block_matching_flow LANGUAGES CXX)

find_package(beeloop 1.0 REQUIRED)

beeloop_add_plugin(NAME block_matching_flow SOURCES block_matching_flow.cpp)
