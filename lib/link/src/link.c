/* Wallbot link protocol; see link.h and docs/link-protocol.md. */
#include "link.h"

#include <math.h>
#include <string.h>

#include "link_mac.h"

/* ---- little-endian helpers ---------------------------------------------- */
static void put_u16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }
static void put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); p[2] = (uint8_t)(v >> 16); p[3] = (uint8_t)(v >> 24);
}
static void put_u64(uint8_t *p, uint64_t v) { put_u32(p, (uint32_t)v); put_u32(p + 4, (uint32_t)(v >> 32)); }
static void put_f32(uint8_t *p, float v) { uint32_t u; memcpy(&u, &v, 4); put_u32(p, u); }
static uint16_t get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}
static uint64_t get_u64(const uint8_t *p) { return (uint64_t)get_u32(p) | ((uint64_t)get_u32(p + 4) << 32); }
static float get_f32(const uint8_t *p) { uint32_t u = get_u32(p); float v; memcpy(&v, &u, 4); return v; }

/* ---- CRC-32 (IEEE 802.3, reflected 0xEDB88320, init and xorout 0xFFFFFFFF) --- */
/* Slicing-by-4 tables: [0] is the classic byte table of the reflected
 * polynomial, [k][i] = ([k-1][i] >> 8) ^ [0][[k-1][i] & 0xFF]. Four
 * independent look-ups per 4 bytes instead of a 4-long dependency chain.
 * const, so they stay in flash (4 KiB); test_link checks them bit by bit. */
static const uint32_t crc_table[4][256] = {
    {
     0x00000000u, 0x77073096u, 0xEE0E612Cu, 0x990951BAu, 0x076DC419u, 0x706AF48Fu,
     0xE963A535u, 0x9E6495A3u, 0x0EDB8832u, 0x79DCB8A4u, 0xE0D5E91Eu, 0x97D2D988u,
     0x09B64C2Bu, 0x7EB17CBDu, 0xE7B82D07u, 0x90BF1D91u, 0x1DB71064u, 0x6AB020F2u,
     0xF3B97148u, 0x84BE41DEu, 0x1ADAD47Du, 0x6DDDE4EBu, 0xF4D4B551u, 0x83D385C7u,
     0x136C9856u, 0x646BA8C0u, 0xFD62F97Au, 0x8A65C9ECu, 0x14015C4Fu, 0x63066CD9u,
     0xFA0F3D63u, 0x8D080DF5u, 0x3B6E20C8u, 0x4C69105Eu, 0xD56041E4u, 0xA2677172u,
     0x3C03E4D1u, 0x4B04D447u, 0xD20D85FDu, 0xA50AB56Bu, 0x35B5A8FAu, 0x42B2986Cu,
     0xDBBBC9D6u, 0xACBCF940u, 0x32D86CE3u, 0x45DF5C75u, 0xDCD60DCFu, 0xABD13D59u,
     0x26D930ACu, 0x51DE003Au, 0xC8D75180u, 0xBFD06116u, 0x21B4F4B5u, 0x56B3C423u,
     0xCFBA9599u, 0xB8BDA50Fu, 0x2802B89Eu, 0x5F058808u, 0xC60CD9B2u, 0xB10BE924u,
     0x2F6F7C87u, 0x58684C11u, 0xC1611DABu, 0xB6662D3Du, 0x76DC4190u, 0x01DB7106u,
     0x98D220BCu, 0xEFD5102Au, 0x71B18589u, 0x06B6B51Fu, 0x9FBFE4A5u, 0xE8B8D433u,
     0x7807C9A2u, 0x0F00F934u, 0x9609A88Eu, 0xE10E9818u, 0x7F6A0DBBu, 0x086D3D2Du,
     0x91646C97u, 0xE6635C01u, 0x6B6B51F4u, 0x1C6C6162u, 0x856530D8u, 0xF262004Eu,
     0x6C0695EDu, 0x1B01A57Bu, 0x8208F4C1u, 0xF50FC457u, 0x65B0D9C6u, 0x12B7E950u,
     0x8BBEB8EAu, 0xFCB9887Cu, 0x62DD1DDFu, 0x15DA2D49u, 0x8CD37CF3u, 0xFBD44C65u,
     0x4DB26158u, 0x3AB551CEu, 0xA3BC0074u, 0xD4BB30E2u, 0x4ADFA541u, 0x3DD895D7u,
     0xA4D1C46Du, 0xD3D6F4FBu, 0x4369E96Au, 0x346ED9FCu, 0xAD678846u, 0xDA60B8D0u,
     0x44042D73u, 0x33031DE5u, 0xAA0A4C5Fu, 0xDD0D7CC9u, 0x5005713Cu, 0x270241AAu,
     0xBE0B1010u, 0xC90C2086u, 0x5768B525u, 0x206F85B3u, 0xB966D409u, 0xCE61E49Fu,
     0x5EDEF90Eu, 0x29D9C998u, 0xB0D09822u, 0xC7D7A8B4u, 0x59B33D17u, 0x2EB40D81u,
     0xB7BD5C3Bu, 0xC0BA6CADu, 0xEDB88320u, 0x9ABFB3B6u, 0x03B6E20Cu, 0x74B1D29Au,
     0xEAD54739u, 0x9DD277AFu, 0x04DB2615u, 0x73DC1683u, 0xE3630B12u, 0x94643B84u,
     0x0D6D6A3Eu, 0x7A6A5AA8u, 0xE40ECF0Bu, 0x9309FF9Du, 0x0A00AE27u, 0x7D079EB1u,
     0xF00F9344u, 0x8708A3D2u, 0x1E01F268u, 0x6906C2FEu, 0xF762575Du, 0x806567CBu,
     0x196C3671u, 0x6E6B06E7u, 0xFED41B76u, 0x89D32BE0u, 0x10DA7A5Au, 0x67DD4ACCu,
     0xF9B9DF6Fu, 0x8EBEEFF9u, 0x17B7BE43u, 0x60B08ED5u, 0xD6D6A3E8u, 0xA1D1937Eu,
     0x38D8C2C4u, 0x4FDFF252u, 0xD1BB67F1u, 0xA6BC5767u, 0x3FB506DDu, 0x48B2364Bu,
     0xD80D2BDAu, 0xAF0A1B4Cu, 0x36034AF6u, 0x41047A60u, 0xDF60EFC3u, 0xA867DF55u,
     0x316E8EEFu, 0x4669BE79u, 0xCB61B38Cu, 0xBC66831Au, 0x256FD2A0u, 0x5268E236u,
     0xCC0C7795u, 0xBB0B4703u, 0x220216B9u, 0x5505262Fu, 0xC5BA3BBEu, 0xB2BD0B28u,
     0x2BB45A92u, 0x5CB36A04u, 0xC2D7FFA7u, 0xB5D0CF31u, 0x2CD99E8Bu, 0x5BDEAE1Du,
     0x9B64C2B0u, 0xEC63F226u, 0x756AA39Cu, 0x026D930Au, 0x9C0906A9u, 0xEB0E363Fu,
     0x72076785u, 0x05005713u, 0x95BF4A82u, 0xE2B87A14u, 0x7BB12BAEu, 0x0CB61B38u,
     0x92D28E9Bu, 0xE5D5BE0Du, 0x7CDCEFB7u, 0x0BDBDF21u, 0x86D3D2D4u, 0xF1D4E242u,
     0x68DDB3F8u, 0x1FDA836Eu, 0x81BE16CDu, 0xF6B9265Bu, 0x6FB077E1u, 0x18B74777u,
     0x88085AE6u, 0xFF0F6A70u, 0x66063BCAu, 0x11010B5Cu, 0x8F659EFFu, 0xF862AE69u,
     0x616BFFD3u, 0x166CCF45u, 0xA00AE278u, 0xD70DD2EEu, 0x4E048354u, 0x3903B3C2u,
     0xA7672661u, 0xD06016F7u, 0x4969474Du, 0x3E6E77DBu, 0xAED16A4Au, 0xD9D65ADCu,
     0x40DF0B66u, 0x37D83BF0u, 0xA9BCAE53u, 0xDEBB9EC5u, 0x47B2CF7Fu, 0x30B5FFE9u,
     0xBDBDF21Cu, 0xCABAC28Au, 0x53B39330u, 0x24B4A3A6u, 0xBAD03605u, 0xCDD70693u,
     0x54DE5729u, 0x23D967BFu, 0xB3667A2Eu, 0xC4614AB8u, 0x5D681B02u, 0x2A6F2B94u,
     0xB40BBE37u, 0xC30C8EA1u, 0x5A05DF1Bu, 0x2D02EF8Du},
    {
     0x00000000u, 0x191B3141u, 0x32366282u, 0x2B2D53C3u, 0x646CC504u, 0x7D77F445u,
     0x565AA786u, 0x4F4196C7u, 0xC8D98A08u, 0xD1C2BB49u, 0xFAEFE88Au, 0xE3F4D9CBu,
     0xACB54F0Cu, 0xB5AE7E4Du, 0x9E832D8Eu, 0x87981CCFu, 0x4AC21251u, 0x53D92310u,
     0x78F470D3u, 0x61EF4192u, 0x2EAED755u, 0x37B5E614u, 0x1C98B5D7u, 0x05838496u,
     0x821B9859u, 0x9B00A918u, 0xB02DFADBu, 0xA936CB9Au, 0xE6775D5Du, 0xFF6C6C1Cu,
     0xD4413FDFu, 0xCD5A0E9Eu, 0x958424A2u, 0x8C9F15E3u, 0xA7B24620u, 0xBEA97761u,
     0xF1E8E1A6u, 0xE8F3D0E7u, 0xC3DE8324u, 0xDAC5B265u, 0x5D5DAEAAu, 0x44469FEBu,
     0x6F6BCC28u, 0x7670FD69u, 0x39316BAEu, 0x202A5AEFu, 0x0B07092Cu, 0x121C386Du,
     0xDF4636F3u, 0xC65D07B2u, 0xED705471u, 0xF46B6530u, 0xBB2AF3F7u, 0xA231C2B6u,
     0x891C9175u, 0x9007A034u, 0x179FBCFBu, 0x0E848DBAu, 0x25A9DE79u, 0x3CB2EF38u,
     0x73F379FFu, 0x6AE848BEu, 0x41C51B7Du, 0x58DE2A3Cu, 0xF0794F05u, 0xE9627E44u,
     0xC24F2D87u, 0xDB541CC6u, 0x94158A01u, 0x8D0EBB40u, 0xA623E883u, 0xBF38D9C2u,
     0x38A0C50Du, 0x21BBF44Cu, 0x0A96A78Fu, 0x138D96CEu, 0x5CCC0009u, 0x45D73148u,
     0x6EFA628Bu, 0x77E153CAu, 0xBABB5D54u, 0xA3A06C15u, 0x888D3FD6u, 0x91960E97u,
     0xDED79850u, 0xC7CCA911u, 0xECE1FAD2u, 0xF5FACB93u, 0x7262D75Cu, 0x6B79E61Du,
     0x4054B5DEu, 0x594F849Fu, 0x160E1258u, 0x0F152319u, 0x243870DAu, 0x3D23419Bu,
     0x65FD6BA7u, 0x7CE65AE6u, 0x57CB0925u, 0x4ED03864u, 0x0191AEA3u, 0x188A9FE2u,
     0x33A7CC21u, 0x2ABCFD60u, 0xAD24E1AFu, 0xB43FD0EEu, 0x9F12832Du, 0x8609B26Cu,
     0xC94824ABu, 0xD05315EAu, 0xFB7E4629u, 0xE2657768u, 0x2F3F79F6u, 0x362448B7u,
     0x1D091B74u, 0x04122A35u, 0x4B53BCF2u, 0x52488DB3u, 0x7965DE70u, 0x607EEF31u,
     0xE7E6F3FEu, 0xFEFDC2BFu, 0xD5D0917Cu, 0xCCCBA03Du, 0x838A36FAu, 0x9A9107BBu,
     0xB1BC5478u, 0xA8A76539u, 0x3B83984Bu, 0x2298A90Au, 0x09B5FAC9u, 0x10AECB88u,
     0x5FEF5D4Fu, 0x46F46C0Eu, 0x6DD93FCDu, 0x74C20E8Cu, 0xF35A1243u, 0xEA412302u,
     0xC16C70C1u, 0xD8774180u, 0x9736D747u, 0x8E2DE606u, 0xA500B5C5u, 0xBC1B8484u,
     0x71418A1Au, 0x685ABB5Bu, 0x4377E898u, 0x5A6CD9D9u, 0x152D4F1Eu, 0x0C367E5Fu,
     0x271B2D9Cu, 0x3E001CDDu, 0xB9980012u, 0xA0833153u, 0x8BAE6290u, 0x92B553D1u,
     0xDDF4C516u, 0xC4EFF457u, 0xEFC2A794u, 0xF6D996D5u, 0xAE07BCE9u, 0xB71C8DA8u,
     0x9C31DE6Bu, 0x852AEF2Au, 0xCA6B79EDu, 0xD37048ACu, 0xF85D1B6Fu, 0xE1462A2Eu,
     0x66DE36E1u, 0x7FC507A0u, 0x54E85463u, 0x4DF36522u, 0x02B2F3E5u, 0x1BA9C2A4u,
     0x30849167u, 0x299FA026u, 0xE4C5AEB8u, 0xFDDE9FF9u, 0xD6F3CC3Au, 0xCFE8FD7Bu,
     0x80A96BBCu, 0x99B25AFDu, 0xB29F093Eu, 0xAB84387Fu, 0x2C1C24B0u, 0x350715F1u,
     0x1E2A4632u, 0x07317773u, 0x4870E1B4u, 0x516BD0F5u, 0x7A468336u, 0x635DB277u,
     0xCBFAD74Eu, 0xD2E1E60Fu, 0xF9CCB5CCu, 0xE0D7848Du, 0xAF96124Au, 0xB68D230Bu,
     0x9DA070C8u, 0x84BB4189u, 0x03235D46u, 0x1A386C07u, 0x31153FC4u, 0x280E0E85u,
     0x674F9842u, 0x7E54A903u, 0x5579FAC0u, 0x4C62CB81u, 0x8138C51Fu, 0x9823F45Eu,
     0xB30EA79Du, 0xAA1596DCu, 0xE554001Bu, 0xFC4F315Au, 0xD7626299u, 0xCE7953D8u,
     0x49E14F17u, 0x50FA7E56u, 0x7BD72D95u, 0x62CC1CD4u, 0x2D8D8A13u, 0x3496BB52u,
     0x1FBBE891u, 0x06A0D9D0u, 0x5E7EF3ECu, 0x4765C2ADu, 0x6C48916Eu, 0x7553A02Fu,
     0x3A1236E8u, 0x230907A9u, 0x0824546Au, 0x113F652Bu, 0x96A779E4u, 0x8FBC48A5u,
     0xA4911B66u, 0xBD8A2A27u, 0xF2CBBCE0u, 0xEBD08DA1u, 0xC0FDDE62u, 0xD9E6EF23u,
     0x14BCE1BDu, 0x0DA7D0FCu, 0x268A833Fu, 0x3F91B27Eu, 0x70D024B9u, 0x69CB15F8u,
     0x42E6463Bu, 0x5BFD777Au, 0xDC656BB5u, 0xC57E5AF4u, 0xEE530937u, 0xF7483876u,
     0xB809AEB1u, 0xA1129FF0u, 0x8A3FCC33u, 0x9324FD72u},
    {
     0x00000000u, 0x01C26A37u, 0x0384D46Eu, 0x0246BE59u, 0x0709A8DCu, 0x06CBC2EBu,
     0x048D7CB2u, 0x054F1685u, 0x0E1351B8u, 0x0FD13B8Fu, 0x0D9785D6u, 0x0C55EFE1u,
     0x091AF964u, 0x08D89353u, 0x0A9E2D0Au, 0x0B5C473Du, 0x1C26A370u, 0x1DE4C947u,
     0x1FA2771Eu, 0x1E601D29u, 0x1B2F0BACu, 0x1AED619Bu, 0x18ABDFC2u, 0x1969B5F5u,
     0x1235F2C8u, 0x13F798FFu, 0x11B126A6u, 0x10734C91u, 0x153C5A14u, 0x14FE3023u,
     0x16B88E7Au, 0x177AE44Du, 0x384D46E0u, 0x398F2CD7u, 0x3BC9928Eu, 0x3A0BF8B9u,
     0x3F44EE3Cu, 0x3E86840Bu, 0x3CC03A52u, 0x3D025065u, 0x365E1758u, 0x379C7D6Fu,
     0x35DAC336u, 0x3418A901u, 0x3157BF84u, 0x3095D5B3u, 0x32D36BEAu, 0x331101DDu,
     0x246BE590u, 0x25A98FA7u, 0x27EF31FEu, 0x262D5BC9u, 0x23624D4Cu, 0x22A0277Bu,
     0x20E69922u, 0x2124F315u, 0x2A78B428u, 0x2BBADE1Fu, 0x29FC6046u, 0x283E0A71u,
     0x2D711CF4u, 0x2CB376C3u, 0x2EF5C89Au, 0x2F37A2ADu, 0x709A8DC0u, 0x7158E7F7u,
     0x731E59AEu, 0x72DC3399u, 0x7793251Cu, 0x76514F2Bu, 0x7417F172u, 0x75D59B45u,
     0x7E89DC78u, 0x7F4BB64Fu, 0x7D0D0816u, 0x7CCF6221u, 0x798074A4u, 0x78421E93u,
     0x7A04A0CAu, 0x7BC6CAFDu, 0x6CBC2EB0u, 0x6D7E4487u, 0x6F38FADEu, 0x6EFA90E9u,
     0x6BB5866Cu, 0x6A77EC5Bu, 0x68315202u, 0x69F33835u, 0x62AF7F08u, 0x636D153Fu,
     0x612BAB66u, 0x60E9C151u, 0x65A6D7D4u, 0x6464BDE3u, 0x662203BAu, 0x67E0698Du,
     0x48D7CB20u, 0x4915A117u, 0x4B531F4Eu, 0x4A917579u, 0x4FDE63FCu, 0x4E1C09CBu,
     0x4C5AB792u, 0x4D98DDA5u, 0x46C49A98u, 0x4706F0AFu, 0x45404EF6u, 0x448224C1u,
     0x41CD3244u, 0x400F5873u, 0x4249E62Au, 0x438B8C1Du, 0x54F16850u, 0x55330267u,
     0x5775BC3Eu, 0x56B7D609u, 0x53F8C08Cu, 0x523AAABBu, 0x507C14E2u, 0x51BE7ED5u,
     0x5AE239E8u, 0x5B2053DFu, 0x5966ED86u, 0x58A487B1u, 0x5DEB9134u, 0x5C29FB03u,
     0x5E6F455Au, 0x5FAD2F6Du, 0xE1351B80u, 0xE0F771B7u, 0xE2B1CFEEu, 0xE373A5D9u,
     0xE63CB35Cu, 0xE7FED96Bu, 0xE5B86732u, 0xE47A0D05u, 0xEF264A38u, 0xEEE4200Fu,
     0xECA29E56u, 0xED60F461u, 0xE82FE2E4u, 0xE9ED88D3u, 0xEBAB368Au, 0xEA695CBDu,
     0xFD13B8F0u, 0xFCD1D2C7u, 0xFE976C9Eu, 0xFF5506A9u, 0xFA1A102Cu, 0xFBD87A1Bu,
     0xF99EC442u, 0xF85CAE75u, 0xF300E948u, 0xF2C2837Fu, 0xF0843D26u, 0xF1465711u,
     0xF4094194u, 0xF5CB2BA3u, 0xF78D95FAu, 0xF64FFFCDu, 0xD9785D60u, 0xD8BA3757u,
     0xDAFC890Eu, 0xDB3EE339u, 0xDE71F5BCu, 0xDFB39F8Bu, 0xDDF521D2u, 0xDC374BE5u,
     0xD76B0CD8u, 0xD6A966EFu, 0xD4EFD8B6u, 0xD52DB281u, 0xD062A404u, 0xD1A0CE33u,
     0xD3E6706Au, 0xD2241A5Du, 0xC55EFE10u, 0xC49C9427u, 0xC6DA2A7Eu, 0xC7184049u,
     0xC25756CCu, 0xC3953CFBu, 0xC1D382A2u, 0xC011E895u, 0xCB4DAFA8u, 0xCA8FC59Fu,
     0xC8C97BC6u, 0xC90B11F1u, 0xCC440774u, 0xCD866D43u, 0xCFC0D31Au, 0xCE02B92Du,
     0x91AF9640u, 0x906DFC77u, 0x922B422Eu, 0x93E92819u, 0x96A63E9Cu, 0x976454ABu,
     0x9522EAF2u, 0x94E080C5u, 0x9FBCC7F8u, 0x9E7EADCFu, 0x9C381396u, 0x9DFA79A1u,
     0x98B56F24u, 0x99770513u, 0x9B31BB4Au, 0x9AF3D17Du, 0x8D893530u, 0x8C4B5F07u,
     0x8E0DE15Eu, 0x8FCF8B69u, 0x8A809DECu, 0x8B42F7DBu, 0x89044982u, 0x88C623B5u,
     0x839A6488u, 0x82580EBFu, 0x801EB0E6u, 0x81DCDAD1u, 0x8493CC54u, 0x8551A663u,
     0x8717183Au, 0x86D5720Du, 0xA9E2D0A0u, 0xA820BA97u, 0xAA6604CEu, 0xABA46EF9u,
     0xAEEB787Cu, 0xAF29124Bu, 0xAD6FAC12u, 0xACADC625u, 0xA7F18118u, 0xA633EB2Fu,
     0xA4755576u, 0xA5B73F41u, 0xA0F829C4u, 0xA13A43F3u, 0xA37CFDAAu, 0xA2BE979Du,
     0xB5C473D0u, 0xB40619E7u, 0xB640A7BEu, 0xB782CD89u, 0xB2CDDB0Cu, 0xB30FB13Bu,
     0xB1490F62u, 0xB08B6555u, 0xBBD72268u, 0xBA15485Fu, 0xB853F606u, 0xB9919C31u,
     0xBCDE8AB4u, 0xBD1CE083u, 0xBF5A5EDAu, 0xBE9834EDu},
    {
     0x00000000u, 0xB8BC6765u, 0xAA09C88Bu, 0x12B5AFEEu, 0x8F629757u, 0x37DEF032u,
     0x256B5FDCu, 0x9DD738B9u, 0xC5B428EFu, 0x7D084F8Au, 0x6FBDE064u, 0xD7018701u,
     0x4AD6BFB8u, 0xF26AD8DDu, 0xE0DF7733u, 0x58631056u, 0x5019579Fu, 0xE8A530FAu,
     0xFA109F14u, 0x42ACF871u, 0xDF7BC0C8u, 0x67C7A7ADu, 0x75720843u, 0xCDCE6F26u,
     0x95AD7F70u, 0x2D111815u, 0x3FA4B7FBu, 0x8718D09Eu, 0x1ACFE827u, 0xA2738F42u,
     0xB0C620ACu, 0x087A47C9u, 0xA032AF3Eu, 0x188EC85Bu, 0x0A3B67B5u, 0xB28700D0u,
     0x2F503869u, 0x97EC5F0Cu, 0x8559F0E2u, 0x3DE59787u, 0x658687D1u, 0xDD3AE0B4u,
     0xCF8F4F5Au, 0x7733283Fu, 0xEAE41086u, 0x525877E3u, 0x40EDD80Du, 0xF851BF68u,
     0xF02BF8A1u, 0x48979FC4u, 0x5A22302Au, 0xE29E574Fu, 0x7F496FF6u, 0xC7F50893u,
     0xD540A77Du, 0x6DFCC018u, 0x359FD04Eu, 0x8D23B72Bu, 0x9F9618C5u, 0x272A7FA0u,
     0xBAFD4719u, 0x0241207Cu, 0x10F48F92u, 0xA848E8F7u, 0x9B14583Du, 0x23A83F58u,
     0x311D90B6u, 0x89A1F7D3u, 0x1476CF6Au, 0xACCAA80Fu, 0xBE7F07E1u, 0x06C36084u,
     0x5EA070D2u, 0xE61C17B7u, 0xF4A9B859u, 0x4C15DF3Cu, 0xD1C2E785u, 0x697E80E0u,
     0x7BCB2F0Eu, 0xC377486Bu, 0xCB0D0FA2u, 0x73B168C7u, 0x6104C729u, 0xD9B8A04Cu,
     0x446F98F5u, 0xFCD3FF90u, 0xEE66507Eu, 0x56DA371Bu, 0x0EB9274Du, 0xB6054028u,
     0xA4B0EFC6u, 0x1C0C88A3u, 0x81DBB01Au, 0x3967D77Fu, 0x2BD27891u, 0x936E1FF4u,
     0x3B26F703u, 0x839A9066u, 0x912F3F88u, 0x299358EDu, 0xB4446054u, 0x0CF80731u,
     0x1E4DA8DFu, 0xA6F1CFBAu, 0xFE92DFECu, 0x462EB889u, 0x549B1767u, 0xEC277002u,
     0x71F048BBu, 0xC94C2FDEu, 0xDBF98030u, 0x6345E755u, 0x6B3FA09Cu, 0xD383C7F9u,
     0xC1366817u, 0x798A0F72u, 0xE45D37CBu, 0x5CE150AEu, 0x4E54FF40u, 0xF6E89825u,
     0xAE8B8873u, 0x1637EF16u, 0x048240F8u, 0xBC3E279Du, 0x21E91F24u, 0x99557841u,
     0x8BE0D7AFu, 0x335CB0CAu, 0xED59B63Bu, 0x55E5D15Eu, 0x47507EB0u, 0xFFEC19D5u,
     0x623B216Cu, 0xDA874609u, 0xC832E9E7u, 0x708E8E82u, 0x28ED9ED4u, 0x9051F9B1u,
     0x82E4565Fu, 0x3A58313Au, 0xA78F0983u, 0x1F336EE6u, 0x0D86C108u, 0xB53AA66Du,
     0xBD40E1A4u, 0x05FC86C1u, 0x1749292Fu, 0xAFF54E4Au, 0x322276F3u, 0x8A9E1196u,
     0x982BBE78u, 0x2097D91Du, 0x78F4C94Bu, 0xC048AE2Eu, 0xD2FD01C0u, 0x6A4166A5u,
     0xF7965E1Cu, 0x4F2A3979u, 0x5D9F9697u, 0xE523F1F2u, 0x4D6B1905u, 0xF5D77E60u,
     0xE762D18Eu, 0x5FDEB6EBu, 0xC2098E52u, 0x7AB5E937u, 0x680046D9u, 0xD0BC21BCu,
     0x88DF31EAu, 0x3063568Fu, 0x22D6F961u, 0x9A6A9E04u, 0x07BDA6BDu, 0xBF01C1D8u,
     0xADB46E36u, 0x15080953u, 0x1D724E9Au, 0xA5CE29FFu, 0xB77B8611u, 0x0FC7E174u,
     0x9210D9CDu, 0x2AACBEA8u, 0x38191146u, 0x80A57623u, 0xD8C66675u, 0x607A0110u,
     0x72CFAEFEu, 0xCA73C99Bu, 0x57A4F122u, 0xEF189647u, 0xFDAD39A9u, 0x45115ECCu,
     0x764DEE06u, 0xCEF18963u, 0xDC44268Du, 0x64F841E8u, 0xF92F7951u, 0x41931E34u,
     0x5326B1DAu, 0xEB9AD6BFu, 0xB3F9C6E9u, 0x0B45A18Cu, 0x19F00E62u, 0xA14C6907u,
     0x3C9B51BEu, 0x842736DBu, 0x96929935u, 0x2E2EFE50u, 0x2654B999u, 0x9EE8DEFCu,
     0x8C5D7112u, 0x34E11677u, 0xA9362ECEu, 0x118A49ABu, 0x033FE645u, 0xBB838120u,
     0xE3E09176u, 0x5B5CF613u, 0x49E959FDu, 0xF1553E98u, 0x6C820621u, 0xD43E6144u,
     0xC68BCEAAu, 0x7E37A9CFu, 0xD67F4138u, 0x6EC3265Du, 0x7C7689B3u, 0xC4CAEED6u,
     0x591DD66Fu, 0xE1A1B10Au, 0xF3141EE4u, 0x4BA87981u, 0x13CB69D7u, 0xAB770EB2u,
     0xB9C2A15Cu, 0x017EC639u, 0x9CA9FE80u, 0x241599E5u, 0x36A0360Bu, 0x8E1C516Eu,
     0x866616A7u, 0x3EDA71C2u, 0x2C6FDE2Cu, 0x94D3B949u, 0x090481F0u, 0xB1B8E695u,
     0xA30D497Bu, 0x1BB12E1Eu, 0x43D23E48u, 0xFB6E592Du, 0xE9DBF6C3u, 0x516791A6u,
     0xCCB0A91Fu, 0x740CCE7Au, 0x66B96194u, 0xDE0506F1u}};

uint32_t link_crc32(const uint8_t *p, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    for (; n >= 4u; p += 4, n -= 4u) {
        c ^= (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
        c = crc_table[3][c & 0xFFu] ^ crc_table[2][(c >> 8) & 0xFFu] ^ crc_table[1][(c >> 16) & 0xFFu] ^
            crc_table[0][c >> 24];
    }
    for (; n > 0u; p++, n--) c = crc_table[0][(c ^ *p) & 0xFFu] ^ (c >> 8);
    return c ^ 0xFFFFFFFFu;
}

/* ---- message catalogue -------------------------------------------------- */
#define ACK_BYTES 10u
#define TELEMETRY_BYTES 78u
#define IMU_BYTES 31u
#define PING_BYTES 8u
#define PONG_BYTES 24u
#define CONFIG_GET_BYTES 2u
#define CONFIG_SET_BYTES 6u
#define SAFE_HOLD_BYTES 2u

static int type_known(uint8_t type) { return type >= LINK_MSG_FORCE_BATCH && type <= LINK_MSG_SAFE_HOLD; }

int link_type_is_command(uint8_t type)
{
    return type == LINK_MSG_FORCE_BATCH || type == LINK_MSG_CONFIG_GET || type == LINK_MSG_CONFIG_SET ||
           type == LINK_MSG_SAFE_HOLD;
}

static const float param_min[LINK_PARAM_LAST + 1u] = {
    0.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.001f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 10.0f, 0.0f, 1.0f};
static const float param_max[LINK_PARAM_LAST + 1u] = {
    0.0f, 10.0f, 100.0f, 1000.0f, 1000.0f, 50.0f, 10.0f, 254.0f, 145.0f, 10000.0f, 10000.0f, 200.0f,
    10000.0f, 60000.0f, 50.0f, 100.0f};

link_reason_t link_param_range(uint16_t param_id, float *min_out, float *max_out)
{
    if (param_id < LINK_PARAM_FIRST || param_id > LINK_PARAM_LAST) return LINK_ERR_UNKNOWN_PARAM;
    *min_out = param_min[param_id];
    *max_out = param_max[param_id];
    return LINK_OK;
}

const char *link_reason_name(link_reason_t r)
{
    switch (r) {
    case LINK_OK: return "OK";
    case LINK_ERR_BAD_CRC: return "BAD_CRC";
    case LINK_ERR_BAD_COBS: return "BAD_COBS";
    case LINK_ERR_TOO_LONG: return "TOO_LONG";
    case LINK_ERR_BAD_VERSION: return "BAD_VERSION";
    case LINK_ERR_UNKNOWN_TYPE: return "UNKNOWN_TYPE";
    case LINK_ERR_BAD_LENGTH: return "BAD_LENGTH";
    case LINK_ERR_STALE_SEQUENCE: return "STALE_SEQUENCE";
    case LINK_ERR_BAD_MAC: return "BAD_MAC";
    case LINK_ERR_MAC_REQUIRED: return "MAC_REQUIRED";
    case LINK_ERR_NON_FINITE: return "NON_FINITE";
    case LINK_ERR_OUT_OF_RANGE: return "OUT_OF_RANGE";
    case LINK_ERR_BAD_PERIOD: return "BAD_PERIOD";
    case LINK_ERR_START_TICK_PAST: return "START_TICK_PAST";
    case LINK_ERR_BUFFER_BUSY: return "BUFFER_BUSY";
    case LINK_ERR_UNKNOWN_PARAM: return "UNKNOWN_PARAM";
    case LINK_ERR_BAD_FLAGS: return "BAD_FLAGS";
    case LINK_ERR_SAFE_HOLD_ACTIVE: return "SAFE_HOLD_ACTIVE";
    case LINK_ERR_BAD_SEGMENT: return "BAD_SEGMENT";
    case LINK_PENDING: return "PENDING";
    }
    return "?";
}

static int reason_known(uint8_t r) { return r <= (uint8_t)LINK_ERR_BAD_SEGMENT; }

/* ---- authentication and replay window ------------------------------------ */
link_reason_t link_auth_init(link_auth_t *auth, const uint8_t *key, size_t key_len, uint32_t session)
{
    memset(auth, 0, sizeof *auth);
    if (key == NULL || key_len == 0u || key_len > LINK_KEY_MAX_BYTES) return LINK_ERR_OUT_OF_RANGE;
    memcpy(auth->key_block, key, key_len);
    auth->session = session;
    auth->has_key = 1;
    return LINK_OK;
}

void link_auth_set_session(link_auth_t *auth, uint32_t session) { auth->session = session; }

void link_replay_init(link_replay_t *w) { memset(w, 0, sizeof *w); }

link_reason_t link_replay_check(const link_replay_t *w, uint32_t seq)
{
    if (!w->started || seq > w->top) return LINK_OK;
    if (seq == w->top) return LINK_ERR_STALE_SEQUENCE;
    uint32_t back = w->top - seq - 1u; /* 0 = just below top */
    if (back >= 32u) return LINK_ERR_STALE_SEQUENCE;
    return (w->seen & (1ul << back)) ? LINK_ERR_STALE_SEQUENCE : LINK_OK;
}

void link_replay_accept(link_replay_t *w, uint32_t seq)
{
    if (!w->started) {
        w->started = 1;
        w->top = seq;
        w->seen = 0;
    } else if (seq > w->top) {
        uint32_t shift = seq - w->top;
        /* the old top becomes bit shift-1 */
        w->seen = (shift >= 32u) ? 0u : ((w->seen << shift) | (1ul << (shift - 1u)));
        if (shift == 32u) w->seen = 1ul << 31;
        w->top = seq;
    } else {
        w->seen |= 1ul << (w->top - seq - 1u);
    }
}

/* ---- receiving ------------------------------------------------------- */
static void decoder_restart(link_decoder_t *d)
{
    d->raw_len = 0;
    d->code = 0;
    d->remaining = 0;
    d->overflow = 0;
}

void link_decoder_init(link_decoder_t *d, const link_rx_config_t *cfg)
{
    d->cfg = *cfg;
    link_replay_init(&d->replay);
    decoder_restart(d);
}

static void raw_append(link_decoder_t *d, uint8_t b)
{
    if (d->raw_len < LINK_MAX_RAW) d->raw[d->raw_len++] = b;
    else d->overflow = 1;
}

/* Validates the complete raw frame in d->raw (see link_decoder_feed). */
static link_reason_t frame_check(link_decoder_t *d, link_frame_t *out)
{
    const uint8_t *r = d->raw;
    size_t n = d->raw_len;
    if (n < LINK_HEADER_BYTES + LINK_CRC_BYTES) return LINK_ERR_BAD_LENGTH;
    if (link_crc32(r, n - LINK_CRC_BYTES) != get_u32(r + n - LINK_CRC_BYTES)) return LINK_ERR_BAD_CRC;
    out->type = r[1];
    out->flags = r[2];
    out->seq = get_u32(r + 3);
    if (r[0] != LINK_VERSION) return LINK_ERR_BAD_VERSION;
    if (r[2] & (uint8_t)~LINK_FLAGS_KNOWN) return LINK_ERR_BAD_FLAGS;
    uint16_t len = get_u16(r + 7);
    int tagged = (r[2] & LINK_FLAG_MAC) != 0;
    size_t body = LINK_HEADER_BYTES + (size_t)len;
    if (len > LINK_MAX_PAYLOAD || n != body + (tagged ? LINK_TAG_BYTES : 0u) + LINK_CRC_BYTES)
        return LINK_ERR_BAD_LENGTH;
    if (!type_known(r[1])) return LINK_ERR_UNKNOWN_TYPE;
    const link_auth_t *auth = d->cfg.auth;
    if (tagged) {
        uint8_t tag[LINK_TAG_BYTES];
        if (auth == NULL || !auth->has_key) return LINK_ERR_BAD_MAC;
        link_mac_compute(auth, r, body, tag);
        if (!link_mac_equal(tag, r + body)) return LINK_ERR_BAD_MAC;
    } else if (link_type_is_command(r[1]) && !d->cfg.allow_unauthenticated) {
        return LINK_ERR_MAC_REQUIRED;
    }
    link_reason_t seq_ok = link_replay_check(&d->replay, out->seq);
    if (seq_ok != LINK_OK) return seq_ok;
    if (tagged || d->cfg.allow_unauthenticated) link_replay_accept(&d->replay, out->seq);
    out->len = len;
    memcpy(out->payload, r + LINK_HEADER_BYTES, len);
    return LINK_OK;
}

link_reason_t link_decoder_feed(link_decoder_t *d, uint8_t byte, link_frame_t *out)
{
    if (byte == 0u) {
        link_reason_t r;
        if (d->code == 0u) return LINK_PENDING; /* idle delimiters between frames */
        out->type = 0;
        out->flags = 0;
        out->seq = 0;
        out->len = 0;
        if (d->overflow) r = LINK_ERR_TOO_LONG;
        else if (d->remaining != 0u) r = LINK_ERR_BAD_COBS;
        else r = frame_check(d, out);
        decoder_restart(d);
        return r;
    }
    if (d->remaining == 0u) {
        /* a code byte: the block before it ended in an implied zero unless it was full */
        if (d->code != 0u && d->code != 0xFFu) raw_append(d, 0u);
        d->code = byte;
        d->remaining = (uint8_t)(byte - 1u);
    } else {
        raw_append(d, byte);
        d->remaining--;
    }
    return LINK_PENDING;
}

size_t link_decoder_feed_buf(link_decoder_t *d, const uint8_t *data, size_t n, link_frame_t *out,
                             link_reason_t *result)
{
    size_t i = 0;
    *result = LINK_PENDING;
    while (i < n) {
        if (d->remaining != 0u && data[i] != 0u) {
            /* the data bytes of the current COBS block, up to a 0x00 or the block's end */
            size_t max = n - i < d->remaining ? n - i : d->remaining;
            size_t room = LINK_MAX_RAW - d->raw_len;
            size_t k = 0;
            if (max > room) max = room; /* the byte path below then flags the overflow */
            for (; k < max && data[i + k] != 0u; k++) d->raw[d->raw_len + k] = data[i + k];
            if (k > 0u) {
                d->raw_len = (uint16_t)(d->raw_len + k);
                d->remaining = (uint8_t)(d->remaining - k);
                i += k;
                continue;
            }
        }
        *result = link_decoder_feed(d, data[i++], out);
        if (*result != LINK_PENDING) break;
    }
    return i;
}

/* ---- payload parsing --------------------------------------------------- */
static link_reason_t expect(const link_frame_t *f, uint8_t type, uint16_t len)
{
    if (f->type != type) return LINK_ERR_UNKNOWN_TYPE;
    return f->len == len ? LINK_OK : LINK_ERR_BAD_LENGTH;
}

static link_reason_t check_finite(const float *v, unsigned n)
{
    for (unsigned i = 0; i < n; i++)
        if (!isfinite(v[i])) return LINK_ERR_NON_FINITE;
    return LINK_OK;
}

/* One force set-point (N): finite and |F| <= max_force_n. */
static link_reason_t force_check(float f, float max_force_n)
{
    if (!isfinite(f)) return LINK_ERR_NON_FINITE;
    return fabsf(f) > max_force_n ? LINK_ERR_OUT_OF_RANGE : LINK_OK;
}

/* Force batch header fields, in the order the parser checks them. */
static link_reason_t batch_header_check(uint16_t period_ms, uint16_t n_points)
{
    if (n_points < 1u || n_points > LINK_BATCH_MAX_POINTS) return LINK_ERR_OUT_OF_RANGE;
    return period_ms == LINK_BATCH_PERIOD_MS ? LINK_OK : LINK_ERR_BAD_PERIOD;
}

link_reason_t link_parse_force_batch(const link_frame_t *f, float max_force_n, link_force_batch_t *out)
{
    const uint8_t *p = f->payload;
    const uint8_t *w = p + LINK_BATCH_HEADER_BYTES;
    if (f->type != LINK_MSG_FORCE_BATCH) return LINK_ERR_UNKNOWN_TYPE;
    if (f->len < LINK_BATCH_HEADER_BYTES) return LINK_ERR_BAD_LENGTH;
    uint16_t period = get_u16(p + 8);
    uint16_t n = get_u16(p + 10);
    unsigned count = (unsigned)n * LINK_MOTORS;
    if (n < 1u || n > LINK_BATCH_MAX_POINTS) return LINK_ERR_OUT_OF_RANGE;
    if (f->len != LINK_BATCH_HEADER_BYTES + 4u * count) return LINK_ERR_BAD_LENGTH;
    link_reason_t r = batch_header_check(period, n);
    /* check every value before writing any: *out changes only for a valid batch */
    for (unsigned i = 0; r == LINK_OK && i < count; i++) r = force_check(get_f32(w + 4u * i), max_force_n);
    if (r != LINK_OK) return r;
    out->batch_id = get_u32(p);
    out->start_tick = get_u32(p + 4);
    out->period_ms = period;
    out->n_points = n;
    float *force = &out->force_n[0][0];
    for (unsigned i = 0; i < count; i++) force[i] = get_f32(w + 4u * i);
    return LINK_OK;
}

link_reason_t link_parse_ack(const link_frame_t *f, link_ack_t *out)
{
    link_reason_t r = expect(f, LINK_MSG_ACK, ACK_BYTES);
    if (r != LINK_OK) return r;
    if (!reason_known(f->payload[1])) return LINK_ERR_OUT_OF_RANGE;
    out->acked_type = f->payload[0];
    out->reason = f->payload[1];
    out->acked_seq = get_u32(f->payload + 2);
    out->batch_id = get_u32(f->payload + 6);
    return LINK_OK;
}

static link_reason_t telemetry_check(const link_telemetry_t *t)
{
    link_reason_t r = check_finite(t->current_a, LINK_MOTORS);
    if (r == LINK_OK) r = check_finite(t->target_force_n, LINK_MOTORS);
    if (r != LINK_OK) return r;
    for (unsigned m = 0; m < LINK_MOTORS; m++)
        if (t->duty[m] > 254u || t->direction[m] < -1 || t->direction[m] > 1) return LINK_ERR_OUT_OF_RANGE;
    if (t->batch_index >= LINK_BATCH_MAX_POINTS && t->batch_index != 0xFFFFu) return LINK_ERR_OUT_OF_RANGE;
    if (t->state > LINK_STATE_LAST) return LINK_ERR_OUT_OF_RANGE;
    return LINK_OK;
}

link_reason_t link_parse_telemetry(const link_frame_t *f, link_telemetry_t *out)
{
    link_telemetry_t t;
    const uint8_t *p = f->payload;
    link_reason_t r = expect(f, LINK_MSG_TELEMETRY, TELEMETRY_BYTES);
    if (r != LINK_OK) return r;
    t.tick = get_u32(p);
    t.timestamp_us = get_u64(p + 4);
    for (unsigned m = 0; m < LINK_MOTORS; m++) {
        t.current_a[m] = get_f32(p + 12 + 4 * m);
        t.duty[m] = p[32 + m];
        t.direction[m] = (int8_t)p[37 + m];
        t.target_force_n[m] = get_f32(p + 42 + 4 * m);
    }
    t.batch_id = get_u32(p + 62);
    t.batch_index = get_u16(p + 66);
    t.underruns = get_u32(p + 68);
    t.state = p[72];
    t.fault_flags = get_u32(p + 73);
    t.link_flags = p[77];
    r = telemetry_check(&t);
    if (r == LINK_OK) *out = t;
    return r;
}

static link_reason_t imu_check(const link_imu_sample_t *s)
{
    link_reason_t r = check_finite(s->v, 3);
    if (r == LINK_OK) r = check_finite(&s->magnitude_g, 1);
    if (r != LINK_OK) return r;
    if (s->node_id == 0xFFu || s->kind > LINK_IMU_KIND_TILT) return LINK_ERR_OUT_OF_RANGE;
    if (s->magnitude_g < 0.0f || s->magnitude_g > 16.0f) return LINK_ERR_OUT_OF_RANGE;
    if (s->kind == LINK_IMU_KIND_WIRE_DIRECTION) {
        float norm = sqrtf(s->v[0] * s->v[0] + s->v[1] * s->v[1] + s->v[2] * s->v[2]);
        if (fabsf(norm - 1.0f) > 0.01f) return LINK_ERR_OUT_OF_RANGE;
    } else {
        for (unsigned i = 0; i < 3u; i++)
            if (fabsf(s->v[i]) > 3.14159265f) return LINK_ERR_OUT_OF_RANGE;
    }
    return LINK_OK;
}

link_reason_t link_parse_imu_sample(const link_frame_t *f, link_imu_sample_t *out)
{
    link_imu_sample_t s;
    const uint8_t *p = f->payload;
    link_reason_t r = expect(f, LINK_MSG_IMU_SAMPLE, IMU_BYTES);
    if (r != LINK_OK) return r;
    s.node_id = p[0];
    s.sample_seq = get_u32(p + 1);
    s.timestamp_us = get_u64(p + 5);
    s.kind = p[13];
    for (unsigned i = 0; i < 3u; i++) s.v[i] = get_f32(p + 14 + 4 * i);
    s.magnitude_g = get_f32(p + 26);
    s.flags = p[30];
    r = imu_check(&s);
    if (r == LINK_OK) *out = s;
    return r;
}

link_reason_t link_parse_ping(const link_frame_t *f, link_ping_t *out)
{
    link_reason_t r = expect(f, LINK_MSG_PING, PING_BYTES);
    if (r == LINK_OK) out->host_time_us = get_u64(f->payload);
    return r;
}

link_reason_t link_parse_pong(const link_frame_t *f, link_pong_t *out)
{
    link_reason_t r = expect(f, LINK_MSG_PONG, PONG_BYTES);
    if (r != LINK_OK) return r;
    out->host_time_us = get_u64(f->payload);
    out->device_time_us = get_u64(f->payload + 8);
    out->device_tick = get_u32(f->payload + 16);
    out->session = get_u32(f->payload + 20);
    return LINK_OK;
}

link_reason_t link_parse_config_get(const link_frame_t *f, link_config_get_t *out)
{
    float lo, hi;
    link_reason_t r = expect(f, LINK_MSG_CONFIG_GET, CONFIG_GET_BYTES);
    if (r != LINK_OK) return r;
    uint16_t id = get_u16(f->payload);
    r = link_param_range(id, &lo, &hi);
    if (r == LINK_OK) out->param_id = id;
    return r;
}

static link_reason_t config_value_check(uint16_t id, float value)
{
    float lo, hi;
    link_reason_t r = link_param_range(id, &lo, &hi);
    if (r != LINK_OK) return r;
    if (!isfinite(value)) return LINK_ERR_NON_FINITE;
    return (value < lo || value > hi) ? LINK_ERR_OUT_OF_RANGE : LINK_OK;
}

static link_reason_t parse_config_pair(const link_frame_t *f, uint8_t type, link_config_set_t *out)
{
    link_reason_t r = expect(f, type, CONFIG_SET_BYTES);
    if (r != LINK_OK) return r;
    uint16_t id = get_u16(f->payload);
    float value = get_f32(f->payload + 2);
    r = config_value_check(id, value);
    if (r == LINK_OK) {
        out->param_id = id;
        out->value = value;
    }
    return r;
}

link_reason_t link_parse_config_set(const link_frame_t *f, link_config_set_t *out)
{
    return parse_config_pair(f, LINK_MSG_CONFIG_SET, out);
}

link_reason_t link_parse_config_value(const link_frame_t *f, link_config_set_t *out)
{
    return parse_config_pair(f, LINK_MSG_CONFIG_VALUE, out);
}

link_reason_t link_parse_safe_hold(const link_frame_t *f, link_safe_hold_t *out)
{
    link_reason_t r = expect(f, LINK_MSG_SAFE_HOLD, SAFE_HOLD_BYTES);
    if (r != LINK_OK) return r;
    if (f->payload[0] > 1u) return LINK_ERR_OUT_OF_RANGE;
    out->hold = f->payload[0];
    out->cause = f->payload[1];
    return LINK_OK;
}

/* ---- sending ----------------------------------------------------------- */
void link_tx_init(link_tx_t *tx, const link_auth_t *auth, uint32_t first_seq)
{
    tx->next_seq = first_seq;
    tx->auth = auth;
}

/* Where the raw frame is staged inside out so that COBS can run in place:
 * the encoder never writes ahead of the byte it reads (see cobs_in_place). */
static size_t stage_offset(size_t raw_len) { return raw_len / 254u + 2u; }

/* COBS-encodes raw[0..n) that sits at out + off (off = stage_offset(n)) into
 * out[0..] and appends the delimiter; returns the length. Each block (a run of
 * up to 254 non-zero bytes) is moved down in one memmove. Before block writes,
 * pos <= i + i/254 + 1 < off + i, so no unread input byte is overwritten. */
static size_t cobs_in_place(uint8_t *out, size_t off, size_t n)
{
    const uint8_t *src = out + off;
    size_t pos = 0, i = 0;
    for (;;) {
        size_t max = n - i < 254u ? n - i : 254u;
        const uint8_t *zero = max ? (const uint8_t *)memchr(src + i, 0, max) : NULL;
        size_t run = zero ? (size_t)(zero - (src + i)) : max;
        memmove(out + pos + 1u, src + i, run);
        out[pos] = (uint8_t)(run + 1u);
        pos += run + 1u;
        i += run;
        if (zero) {
            i++; /* the zero is the block's end; data ending in a zero needs one more (empty) block */
            if (i == n) {
                out[pos++] = 1u;
                break;
            }
        } else if (run < 254u || i == n) {
            break; /* end of data (a full 0xFF block needs no trailing block) */
        }
    }
    out[pos++] = 0u;
    return pos;
}

/* Payload serialisers write into p (the payload area of the staged frame). */
typedef void (*serialise_fn)(uint8_t *p, const void *m);

static size_t encode_staged(link_tx_t *tx, uint8_t type, uint16_t len, serialise_fn ser, const void *m,
                            uint8_t *out, size_t cap)
{
    const link_auth_t *auth = tx->auth;
    int tagged = auth != NULL && auth->has_key;
    size_t body = LINK_HEADER_BYTES + (size_t)len;
    size_t raw_len = body + (tagged ? LINK_TAG_BYTES : 0u) + LINK_CRC_BYTES;
    size_t off = stage_offset(raw_len);
    if (len > LINK_MAX_PAYLOAD || !type_known(type) || out == NULL || cap < off + raw_len) return 0;
    uint8_t *r = out + off;
    r[0] = LINK_VERSION;
    r[1] = type;
    r[2] = tagged ? LINK_FLAG_MAC : 0u;
    put_u32(r + 3, tx->next_seq);
    put_u16(r + 7, len);
    ser(r + LINK_HEADER_BYTES, m);
    if (tagged) link_mac_compute(auth, r, body, r + body);
    put_u32(r + raw_len - LINK_CRC_BYTES, link_crc32(r, raw_len - LINK_CRC_BYTES));
    tx->next_seq++;
    return cobs_in_place(out, off, raw_len);
}

typedef struct {
    const uint8_t *bytes;
    uint16_t len;
} raw_payload_t;

static void ser_raw(uint8_t *p, const void *m)
{
    const raw_payload_t *rp = (const raw_payload_t *)m;
    if (rp->len) memmove(p, rp->bytes, rp->len);
}

size_t link_encode_frame(link_tx_t *tx, uint8_t type, const uint8_t *payload, uint16_t len, uint8_t *out, size_t cap)
{
    raw_payload_t rp;
    if (len > 0u && payload == NULL) return 0;
    rp.bytes = payload;
    rp.len = len;
    return encode_staged(tx, type, len, ser_raw, &rp, out, cap);
}

static void ser_force_batch(uint8_t *p, const void *m)
{
    const link_force_batch_t *b = (const link_force_batch_t *)m;
    put_u32(p, b->batch_id);
    put_u32(p + 4, b->start_tick);
    put_u16(p + 8, b->period_ms);
    put_u16(p + 10, b->n_points);
    const float *force = &b->force_n[0][0];
    for (unsigned i = 0; i < (unsigned)b->n_points * LINK_MOTORS; i++)
        put_f32(p + LINK_BATCH_HEADER_BYTES + 4u * i, force[i]);
}

size_t link_encode_force_batch(link_tx_t *tx, const link_force_batch_t *m, float max_force_n, uint8_t *out, size_t cap)
{
    link_reason_t r = batch_header_check(m->period_ms, m->n_points);
    unsigned count = (unsigned)m->n_points * LINK_MOTORS;
    for (unsigned i = 0; r == LINK_OK && i < count; i++) r = force_check((&m->force_n[0][0])[i], max_force_n);
    if (r != LINK_OK) return 0;
    return encode_staged(tx, LINK_MSG_FORCE_BATCH, (uint16_t)(LINK_BATCH_HEADER_BYTES + 4u * count), ser_force_batch,
                         m, out, cap);
}

static void ser_ack(uint8_t *p, const void *m)
{
    const link_ack_t *a = (const link_ack_t *)m;
    p[0] = a->acked_type;
    p[1] = a->reason;
    put_u32(p + 2, a->acked_seq);
    put_u32(p + 6, a->batch_id);
}

size_t link_encode_ack(link_tx_t *tx, const link_ack_t *m, uint8_t *out, size_t cap)
{
    if (!reason_known(m->reason)) return 0;
    return encode_staged(tx, LINK_MSG_ACK, ACK_BYTES, ser_ack, m, out, cap);
}

static void ser_telemetry(uint8_t *p, const void *m)
{
    const link_telemetry_t *t = (const link_telemetry_t *)m;
    put_u32(p, t->tick);
    put_u64(p + 4, t->timestamp_us);
    for (unsigned i = 0; i < LINK_MOTORS; i++) {
        put_f32(p + 12 + 4 * i, t->current_a[i]);
        p[32 + i] = t->duty[i];
        p[37 + i] = (uint8_t)t->direction[i];
        put_f32(p + 42 + 4 * i, t->target_force_n[i]);
    }
    put_u32(p + 62, t->batch_id);
    put_u16(p + 66, t->batch_index);
    put_u32(p + 68, t->underruns);
    p[72] = t->state;
    put_u32(p + 73, t->fault_flags);
    p[77] = t->link_flags;
}

size_t link_encode_telemetry(link_tx_t *tx, const link_telemetry_t *m, uint8_t *out, size_t cap)
{
    if (telemetry_check(m) != LINK_OK) return 0;
    return encode_staged(tx, LINK_MSG_TELEMETRY, TELEMETRY_BYTES, ser_telemetry, m, out, cap);
}

static void ser_imu(uint8_t *p, const void *m)
{
    const link_imu_sample_t *s = (const link_imu_sample_t *)m;
    p[0] = s->node_id;
    put_u32(p + 1, s->sample_seq);
    put_u64(p + 5, s->timestamp_us);
    p[13] = s->kind;
    for (unsigned i = 0; i < 3u; i++) put_f32(p + 14 + 4 * i, s->v[i]);
    put_f32(p + 26, s->magnitude_g);
    p[30] = s->flags;
}

size_t link_encode_imu_sample(link_tx_t *tx, const link_imu_sample_t *m, uint8_t *out, size_t cap)
{
    if (imu_check(m) != LINK_OK) return 0;
    return encode_staged(tx, LINK_MSG_IMU_SAMPLE, IMU_BYTES, ser_imu, m, out, cap);
}

static void ser_ping(uint8_t *p, const void *m) { put_u64(p, ((const link_ping_t *)m)->host_time_us); }

size_t link_encode_ping(link_tx_t *tx, const link_ping_t *m, uint8_t *out, size_t cap)
{
    return encode_staged(tx, LINK_MSG_PING, PING_BYTES, ser_ping, m, out, cap);
}

static void ser_pong(uint8_t *p, const void *m)
{
    const link_pong_t *g = (const link_pong_t *)m;
    put_u64(p, g->host_time_us);
    put_u64(p + 8, g->device_time_us);
    put_u32(p + 16, g->device_tick);
    put_u32(p + 20, g->session);
}

size_t link_encode_pong(link_tx_t *tx, const link_pong_t *m, uint8_t *out, size_t cap)
{
    return encode_staged(tx, LINK_MSG_PONG, PONG_BYTES, ser_pong, m, out, cap);
}

static void ser_config_get(uint8_t *p, const void *m) { put_u16(p, ((const link_config_get_t *)m)->param_id); }

size_t link_encode_config_get(link_tx_t *tx, const link_config_get_t *m, uint8_t *out, size_t cap)
{
    float lo, hi;
    if (link_param_range(m->param_id, &lo, &hi) != LINK_OK) return 0;
    return encode_staged(tx, LINK_MSG_CONFIG_GET, CONFIG_GET_BYTES, ser_config_get, m, out, cap);
}

static void ser_config_pair(uint8_t *p, const void *m)
{
    const link_config_set_t *c = (const link_config_set_t *)m;
    put_u16(p, c->param_id);
    put_f32(p + 2, c->value);
}

size_t link_encode_config_set(link_tx_t *tx, const link_config_set_t *m, uint8_t *out, size_t cap)
{
    if (config_value_check(m->param_id, m->value) != LINK_OK) return 0;
    return encode_staged(tx, LINK_MSG_CONFIG_SET, CONFIG_SET_BYTES, ser_config_pair, m, out, cap);
}

size_t link_encode_config_value(link_tx_t *tx, const link_config_set_t *m, uint8_t *out, size_t cap)
{
    if (config_value_check(m->param_id, m->value) != LINK_OK) return 0;
    return encode_staged(tx, LINK_MSG_CONFIG_VALUE, CONFIG_SET_BYTES, ser_config_pair, m, out, cap);
}

static void ser_safe_hold(uint8_t *p, const void *m)
{
    const link_safe_hold_t *s = (const link_safe_hold_t *)m;
    p[0] = s->hold;
    p[1] = s->cause;
}

size_t link_encode_safe_hold(link_tx_t *tx, const link_safe_hold_t *m, uint8_t *out, size_t cap)
{
    if (m->hold > 1u) return 0;
    return encode_staged(tx, LINK_MSG_SAFE_HOLD, SAFE_HOLD_BYTES, ser_safe_hold, m, out, cap);
}
