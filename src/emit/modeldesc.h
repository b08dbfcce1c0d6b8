/* emit/modeldesc: modelDescription.xml (FMI 2.0) from the variable table, written with
 * libxml2's xmlTextWriter. Capability flags and log categories are the runtime's own
 * (templates/kf_runtime_info.h); everything about variables comes from the table.
 */
#ifndef KF_EMIT_MODELDESC_H
#define KF_EMIT_MODELDESC_H

#include <stddef.h>

#include "base/base.h"
#include "emit/vartable.h"

/* a GUID in braces ("{8-4-4-4-12}", 38 characters and the NUL) computed from the bytes of the
 * generated code: the same code gives the same GUID */
void emit_guid(char out[39], const void* data, size_t n);

/* the UTC time "YYYY-MM-DDThh:mm:ssZ" for generationDateAndTime: SOURCE_DATE_EPOCH (seconds
 * since 1970, as reproducible builds define it) when that is set to a number, else now */
void emit_generation_time(char out[21]);

/* writes modelDescription.xml for table t into out (appended, NUL-terminated).
 * guid: as written into kf_guid; date_time: NULL for emit_generation_time.
 * Checks the table first (emit_vartable_check); returns BASE_OK or the error recorded. */
base_code emit_modeldesc_write(base_buf* out, base_diags* diags, const emit_vartable* t,
                               const char* guid, const char* date_time);
/* the same, declaring source_files (names in the FMU's sources/) as <SourceFiles> of both
 * interfaces, so that importers can rebuild the binary */
base_code emit_modeldesc_write_sources(base_buf* out, base_diags* diags, const emit_vartable* t,
                                       const char* guid, const char* date_time,
                                       const char* const* source_files, int nsource_files);

#endif
