# firmware/src/svc: the service mode's command authentication (library
# wmr_auth, wmr/auth.h) and its channel names (wmr/svc_channels.h).
# docs/service.md. HMAC-SHA256 from OpenSSL (libssl-dev, and libssl-dev:arm64
# for the aarch64 build); without it there is no wmr_auth (`if(TARGET wmr_auth)`).
find_package(OpenSSL COMPONENTS Crypto)
if(NOT OPENSSL_CRYPTO_LIBRARY)
  message(STATUS "firmware/src/svc: OpenSSL's libcrypto not found (libssl-dev): no wmr_auth")
  return()
endif()

add_library(wmr_auth STATIC auth.c)
target_include_directories(wmr_auth PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wmr_auth PUBLIC OpenSSL::Crypto)
wmr_warnings(wmr_auth)
